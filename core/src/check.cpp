#include "lapnav/core/check.hpp"

#include <cstdio>
#include <cstdlib>

namespace lapnav::core {

void check_failed(std::string_view condition, std::string_view message, const char* file, int line) {
  std::fprintf(stderr, "lapnav: internal error at %s:%d: %.*s (%.*s does not hold)\n", file, line,
               static_cast<int>(message.size()), message.data(), static_cast<int>(condition.size()), condition.data());
  std::abort();
}

}  // namespace lapnav::core
