#include "youbot/server/api/colour_registry.hpp"

#include <cmath>

namespace youbot::server {

using nlohmann::json;

json ToJson(const perception::ColourFilter& f) {
  return {{"hue", {f.hue[0], f.hue[1]}},
          {"saturation", {f.saturation[0], f.saturation[1]}},
          {"lightness", {f.lightness[0], f.lightness[1]}}};
}

tl::expected<perception::ColourFilter, std::pair<std::string, std::string>> ColourFilterFromJson(const json& j) {
  using Err = std::pair<std::string, std::string>;
  if (!j.is_object()) return tl::unexpected(Err{"body", "must be an object"});
  for (const auto& item : j.items()) {
    if (item.key() != "hue" && item.key() != "saturation" && item.key() != "lightness") {
      return tl::unexpected(Err{item.key(), "unknown field (expected hue, saturation, lightness)"});
    }
  }
  perception::ColourFilter f;
  const std::pair<const char*, Eigen::Vector2d*> fields[] = {
      {"hue", &f.hue}, {"saturation", &f.saturation}, {"lightness", &f.lightness}};
  for (const auto& [key, out] : fields) {
    if (!j.contains(key)) return tl::unexpected(Err{key, "required: [lo, hi]"});
    const json& v = j[key];
    if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number() ||
        !std::isfinite(v[0].get<double>()) || !std::isfinite(v[1].get<double>())) {
      return tl::unexpected(Err{key, "must be [lo, hi], two finite numbers"});
    }
    *out = Eigen::Vector2d(v[0].get<double>(), v[1].get<double>());
  }
  if (f.hue.minCoeff() < 0 || f.hue.maxCoeff() > 360) return tl::unexpected(Err{"hue", "degrees within [0, 360] (lo > hi wraps through 0)"});
  for (const auto& [key, range] : {std::pair<const char*, Eigen::Vector2d>{"saturation", f.saturation},
                                   std::pair<const char*, Eigen::Vector2d>{"lightness", f.lightness}}) {
    if (range.minCoeff() < 0 || range.maxCoeff() > 1 || range[0] > range[1]) {
      return tl::unexpected(Err{key, "must be [lo, hi] with 0 <= lo <= hi <= 1"});
    }
  }
  if (auto ok = perception::ValidateColourFilter(f); !ok) return tl::unexpected(Err{"body", ok.error().message});
  return f;
}

ColourRegistry::ColourRegistry(Store& store) : store_(store) {}

bool ColourRegistry::IsValidName(const std::string& name) {
  if (name.empty() || name.size() > 32) return false;
  for (const char c : name) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-')) return false;
  }
  return true;
}

core::Expected<void> ColourRegistry::Load() {
  const auto installed = store_.GetFlag("default_colours_installed");
  if (!installed) return tl::unexpected(installed.error());
  if (!*installed) {
    if (auto ok = RestoreDefaults(); !ok) return ok;
  }
  const auto rows = store_.Colours();
  if (!rows) return tl::unexpected(rows.error());
  std::lock_guard<std::mutex> lock(mutex_);
  filters_.clear();
  for (const auto& [name, text] : *rows) {
    const auto f = ColourFilterFromJson(json::parse(text, nullptr, false));
    if (f) filters_[name] = *f;
  }
  return {};
}

std::map<std::string, perception::ColourFilter> ColourRegistry::All() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return filters_;
}

core::Expected<perception::ColourFilter> ColourRegistry::Get(const std::string& name) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = filters_.find(name);
  if (it == filters_.end()) return core::MakeError(core::ErrorCode::kNotFound, "no colour named '" + name + "'", "colour");
  return it->second;
}

core::Expected<void> ColourRegistry::Put(const std::string& name, const perception::ColourFilter& filter) {
  if (auto ok = perception::ValidateColourFilter(filter); !ok) return ok;
  std::lock_guard<std::mutex> put_lock(put_mutex_);  // the count check and the write as one
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (filters_.count(name) == 0 && filters_.size() >= kMaxColours) {
      return core::MakeError(core::ErrorCode::kBusy,
                             std::to_string(filters_.size()) + " colours are stored (at most " +
                                 std::to_string(kMaxColours) + "); delete one first",
                             core::Condition::kLimitReached);
    }
  }
  if (auto ok = store_.PutColour(name, ToJson(filter).dump()); !ok) return ok;
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = filters_.find(name);
  previous_[name] = it == filters_.end() ? std::nullopt : std::optional<perception::ColourFilter>(it->second);
  filters_[name] = filter;
  return {};
}

core::Expected<bool> ColourRegistry::Delete(const std::string& name) {
  std::lock_guard<std::mutex> put_lock(put_mutex_);
  const auto deleted = store_.DeleteColour(name);
  if (!deleted) return deleted;
  std::lock_guard<std::mutex> lock(mutex_);
  if (const auto it = filters_.find(name); it != filters_.end()) {
    previous_[name] = it->second;
    filters_.erase(it);
  }
  return *deleted;
}

core::Expected<std::optional<perception::ColourFilter>> ColourRegistry::Undo(const std::string& name) {
  std::lock_guard<std::mutex> put_lock(put_mutex_);
  std::optional<perception::ColourFilter> before;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = previous_.find(name);
    if (it == previous_.end()) {
      return core::MakeError(core::ErrorCode::kNotFound, "no change of colour '" + name + "' to undo",
                             "nothing_to_undo");
    }
    before = it->second;
  }
  if (before) {
    if (auto ok = store_.PutColour(name, ToJson(*before).dump()); !ok) return tl::unexpected(ok.error());
  } else if (auto ok = store_.DeleteColour(name); !ok) {
    return tl::unexpected(ok.error());
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (before) filters_[name] = *before;
  else filters_.erase(name);
  previous_.erase(name);  // one step: undo is not redone by a second undo
  return before;
}

core::Expected<void> ColourRegistry::RestoreDefaults() {
  for (const auto& [name, filter] : perception::MakeDefaultColourFilters()) {
    if (auto ok = Put(name, filter); !ok) return ok;
    std::lock_guard<std::mutex> lock(mutex_);
    previous_.erase(name);  // installing the defaults is no change a user undoes
  }
  return store_.SetFlag("default_colours_installed", true);
}

}  // namespace youbot::server
