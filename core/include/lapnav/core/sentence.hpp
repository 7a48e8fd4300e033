#pragma once
// Sentences with numbers in them, for errors and warnings: printf's format with up to two
// doubles (a sentence longer than 255 characters is cut).
#include <cstdio>
#include <string>

namespace lapnav::core {

inline std::string sentence(const char* format, double a, double b = 0) {
  char s[256];
  std::snprintf(s, sizeof s, format, a, b);
  return s;
}

}  // namespace lapnav::core
