#include "engine/avoidance.h"

namespace saa::engine {

std::string_view ToString(SolveStatus s) {
  switch (s) {
    case SolveStatus::kOk: return "ok";
    case SolveStatus::kStopped: return "stopped";
    case SolveStatus::kFallback: return "fallback";
  }
  return "?";
}

}  // namespace saa::engine
