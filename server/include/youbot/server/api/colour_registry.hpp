#pragma once
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "youbot/core/error.hpp"
#include "youbot/perception/cloud/colour_filter.hpp"
#include "youbot/server/runtime/store.hpp"

namespace youbot::server {

/// The named colour filters, persisted in the Store. The defaults are installed once, on the
/// first start with an empty database; a deleted default stays deleted until RestoreDefaults().
class ColourRegistry {
 public:
  explicit ColourRegistry(Store& store);
  core::Expected<void> Load();

  std::map<std::string, perception::ColourFilter> All() const;
  core::Expected<perception::ColourFilter> Get(const std::string& name) const;
  /// Validates and persists (acknowledged only after the write).
  /// kBusy "limit_reached" for a new name when kMaxColours are stored (replacing one is fine).
  core::Expected<void> Put(const std::string& name, const perception::ColourFilter& filter);
  static constexpr std::size_t kMaxColours = 64;
  core::Expected<bool> Delete(const std::string& name);
  core::Expected<void> RestoreDefaults();
  /// Undoes the last Put or Delete of `name` (one step, kept in memory since the start): puts the
  /// filter it replaced back, or deletes a name that was new. @returns the filter now stored, or
  /// nullopt when the name was deleted; kNotFound (condition "nothing_to_undo") without a change.
  core::Expected<std::optional<perception::ColourFilter>> Undo(const std::string& name);

  /// 1–32 characters of [a-z0-9_-].
  static bool IsValidName(const std::string& name);

 private:
  Store& store_;
  std::mutex put_mutex_;
  mutable std::mutex mutex_;
  std::map<std::string, perception::ColourFilter> filters_;
  /// Per name, what the last change replaced (nullopt: the name did not exist).
  std::map<std::string, std::optional<perception::ColourFilter>> previous_;
};

nlohmann::json ToJson(const perception::ColourFilter& f);
/// {"hue":[lo,hi],"saturation":[lo,hi],"lightness":[lo,hi]}; 422 naming the field.
tl::expected<perception::ColourFilter, std::pair<std::string, std::string>> ColourFilterFromJson(
    const nlohmann::json& j);

}  // namespace youbot::server
