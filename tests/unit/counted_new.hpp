#pragma once
// Counts the calls to operator new in a test binary that links counted_new.cpp, so that a test
// can say that a frame allocates nothing. GL's own allocations are C (malloc) and are not the
// caller's: they are not counted.
#include <cstddef>

namespace lapnav::testing {

std::size_t new_calls();  // since the program started

}  // namespace lapnav::testing
