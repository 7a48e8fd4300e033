#include "commands.hpp"

#include <cstdio>

namespace lapnav::app {

int fail(std::string_view command, std::string_view sentence) {
  std::fprintf(stderr, "lapnav %.*s: %.*s\n", static_cast<int>(command.size()), command.data(),
               static_cast<int>(sentence.size()), sentence.data());
  return 1;
}

}  // namespace lapnav::app
