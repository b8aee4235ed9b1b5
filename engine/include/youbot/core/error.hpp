#pragma once
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include <tl/expected.hpp>

namespace youbot::core {

/// Why a request could not be met. This is part of the API: to_string() is sent as
/// `error.code`, and server/api maps each value to an HTTP status. Append only.
enum class ErrorCode {
  kInvalidArgument,  ///< Malformed or non-finite input.
  kNotFound,         ///< Unknown object id / named pose / colour.
  kBusy,             ///< Cannot accept this in the current state (e-stop, lease, task running).
  kUnreachable,      ///< Target outside the reachable workspace.
  kJointLimit,       ///< Only limit-violating solutions exist.
  kNoGraspFound,     ///< No admissible grasp candidate.
  kNoPathFound,      ///< Navigation trapped, or no placing pose on the surface.
  kHardwareFault,    ///< Backend fault, stale state, or watchdog stop.
  kInternal,         ///< An invariant failed: a bug. Always logged.
  // Why a task ended without success (the task object's error.code), beside the above:
  kObjectNotFound,          ///< the object's colour was not seen: memory, turns and exploration spent
  kReleaseSurfaceNotFound,  ///< the release colour was not seen, or it has no horizontal top
  kGraspFailed,             ///< the gripper closed on nothing (or lost the object), retries spent
  kCancelled,               ///< cancelled by an operator or a scene reset
  kEStop,                   ///< the emergency stop was latched
};

/// snake_case wire name of a code, e.g. "unreachable", "no_grasp".
std::string_view to_string(ErrorCode code);

/// Conditions a caller branches on (the rest of Error::condition names a field or a rule for
/// people and clients). Sent as error.details.condition under their wire names.
enum class Condition {
  kEStop,                    ///< "estop": the emergency stop is latched
  kQueueFull,                ///< "queue_full": the task queue holds its maximum
  kLimitReached,             ///< "limit_reached": a stored-item limit
  kGoalBlocked,              ///< "goal_blocked": a navigation goal inside an obstacle
  kObjectLargerThanSurface,  ///< "object_larger_than_surface": no placing fits the object
  kNoTopSurface,             ///< "no_top_surface": the support points hold no horizontal top
};

inline std::string_view to_string(Condition condition) {
  switch (condition) {  // no default: -Werror=switch rejects an unnamed new condition
    case Condition::kEStop: return "estop";
    case Condition::kQueueFull: return "queue_full";
    case Condition::kLimitReached: return "limit_reached";
    case Condition::kGoalBlocked: return "goal_blocked";
    case Condition::kObjectLargerThanSurface: return "object_larger_than_surface";
    case Condition::kNoTopSurface: return "no_top_surface";
  }
  return "";
}

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;    ///< Names the offending value, e.g. "q[3] = 2.9 rad > 2.7 rad".
  std::string condition;  ///< Machine-readable violated condition, e.g. "dexterous_workspace";
                          ///< empty when the code says it all. Sent as error.details.condition.
  /// Whether this is the typed condition `c` (branch on this, not on the string).
  bool Is(Condition c) const { return condition == to_string(c); }
};

template <typename T>
using Expected = tl::expected<T, Error>;

/// Usage: `if (!std::isfinite(x)) return MakeError(ErrorCode::kInvalidArgument, "...");`
inline tl::unexpected<Error> MakeError(ErrorCode code, std::string message,
                                       std::string condition = {}) {
  return tl::unexpected<Error>(Error{code, std::move(message), std::move(condition)});
}
/// The same with a typed condition.
inline tl::unexpected<Error> MakeError(ErrorCode code, std::string message, Condition condition) {
  return tl::unexpected<Error>(Error{code, std::move(message), std::string(to_string(condition))});
}

inline std::string_view to_string(ErrorCode code) {
  switch (code) {  // no default: -Werror=switch rejects an unnamed new code
    case ErrorCode::kInvalidArgument: return "invalid_argument";
    case ErrorCode::kNotFound: return "not_found";
    case ErrorCode::kBusy: return "busy";
    case ErrorCode::kUnreachable: return "unreachable";
    case ErrorCode::kJointLimit: return "joint_limit";
    case ErrorCode::kNoGraspFound: return "no_grasp";
    case ErrorCode::kNoPathFound: return "no_path";
    case ErrorCode::kHardwareFault: return "hardware_fault";
    case ErrorCode::kInternal: return "internal";
    case ErrorCode::kObjectNotFound: return "object_not_found";
    case ErrorCode::kReleaseSurfaceNotFound: return "release_surface_not_found";
    case ErrorCode::kGraspFailed: return "grasp_failed";
    case ErrorCode::kCancelled: return "cancelled";
    case ErrorCode::kEStop: return "estop";
  }
  return "internal";
}

}  // namespace youbot::core

/// Caller bugs (violated preconditions) throw std::logic_error; expected outcomes never do.
#define YOUBOT_THROW_UNLESS(cond)                                                     \
  do {                                                                                \
    if (!(cond)) {                                                                    \
      throw std::logic_error(std::string(__FILE__) + ":" + std::to_string(__LINE__) + \
                             ": precondition failed: " #cond);                        \
    }                                                                                 \
  } while (false)
