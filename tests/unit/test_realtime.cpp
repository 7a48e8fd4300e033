// The process's real-time memory setup (hal/realtime.hpp): the heap reservation, in a child
// process each (mallopt is process-wide and cannot be undone), against glibc's own accounts
// (malloc_info's heaps, mallinfo2's arena bytes); and ProcessRealtime doing only what it is asked.
#include "lapnav/hal/realtime.hpp"

#include <malloc.h>

#include <gtest/gtest.h>

#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

// gcc says __SANITIZE_ADDRESS__ and __SANITIZE_THREAD__, clang __has_feature (which gcc 12 lacks).
#if defined(__SANITIZE_ADDRESS__)
#define LAPNAV_ASAN 1
#elif defined(__SANITIZE_THREAD__)
#define LAPNAV_TSAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define LAPNAV_ASAN 1
#elif __has_feature(thread_sanitizer)
#define LAPNAV_TSAN 1
#endif
#endif

namespace lapnav::hal {
namespace {

#if !defined(LAPNAV_ASAN) && !defined(LAPNAV_TSAN)
constexpr std::size_t kPad = 8u << 20;

// How many arenas glibc's malloc has, by its own report.
int arenas() {
  char* text = nullptr;
  std::size_t size = 0;
  FILE* f = open_memstream(&text, &size);
  malloc_info(0, f);
  std::fclose(f);
  int n = 0;
  for (std::string s(text, size); s.find("<heap nr=") != std::string::npos; s.erase(0, s.find("<heap nr=") + 1)) ++n;
  std::free(text);
  return n;
}

// Four threads, each allocating while all four are alive: their arenas, counted.
int arenas_with_four_threads() {
  std::vector<std::thread> threads;
  std::vector<void*> blocks(4);
  int started = 0;
  std::mutex m;
  std::condition_variable all_in;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      blocks[t] = std::malloc(1000);
      std::unique_lock lock(m);
      ++started;
      all_in.notify_all();
      all_in.wait(lock, [&] { return started == 4; });
    });
  for (std::thread& t : threads) t.join();
  for (void* b : blocks) std::free(b);
  return arenas();
}

// How much the heap grows when a run of 64 KiB blocks (below glibc's first mmap threshold, 128
// KiB) first makes it grow.
std::size_t first_growth() {
  const std::size_t before = mallinfo2().arena;
  std::vector<void*> held;
  while (mallinfo2().arena == before) held.push_back(std::malloc(64u << 10));
  const std::size_t grown = mallinfo2().arena - before;
  for (void* b : held) std::free(b);
  return grown;
}

// Exits 0 when `check` holds, else 1 with what was seen on stderr.
void in_child(bool reserve, bool (*check)(int arenas, std::size_t growth)) {
  if (reserve) {
    RealtimeReport report;
    reserve_heap(kPad, 32u << 20, report);
    if (report.applied.size() != 1) std::_Exit(2);
  }
  const int n = arenas_with_four_threads();
  const std::size_t growth = first_growth();
  std::fprintf(stderr, "arenas %d, first growth %zu bytes\n", n, growth);
  std::_Exit(check(n, growth) ? 0 : 1);
}

TEST(ReserveHeap, EveryThreadAllocatesFromOneArenaThatGrowsByThePad) {
  EXPECT_EXIT(in_child(true, [](int n, std::size_t growth) { return n == 1 && growth >= kPad; }),
              testing::ExitedWithCode(0), "");
  // Without it, glibc gives threads arenas of their own and grows a heap by less.
  EXPECT_EXIT(in_child(false, [](int n, std::size_t growth) { return n > 1 && growth < kPad; }),
              testing::ExitedWithCode(0), "");
}
#else
TEST(ReserveHeap, TheSanitizersAllocatorIsReportedNotPretendedFor) {
#ifdef LAPNAV_ASAN
  RealtimeReport report;
  reserve_heap(8u << 20, 32u << 20, report);  // ASan's mallopt refuses: the line says so
  ASSERT_EQ(report.refused.size(), 1u);
  EXPECT_NE(report.refused[0].find("not glibc's malloc"), std::string::npos) << report.refused[0];
  EXPECT_TRUE(report.applied.empty());
#else
  GTEST_SKIP() << "ThreadSanitizer's allocator: mallopt reaches glibc, whose heap it does not use";
#endif
}
#endif

TEST(ProcessRealtime, AppliesOnlyWhatItIsAsked) {
  RealtimeReport report;
  { const ProcessRealtime none(false, false, report); }
  EXPECT_TRUE(report.applied.empty());
  EXPECT_TRUE(report.refused.empty());
  { const ProcessRealtime dma_only(false, true, report); }
  ASSERT_EQ(report.applied.size() + report.refused.size(),
            1u);  // held here as root, refused elsewhere: said either way
  for (const auto* lines : {&report.applied, &report.refused})
    for (const std::string& line : *lines) EXPECT_NE(line.find("cpu_dma_latency"), std::string::npos) << line;
}

}  // namespace
}  // namespace lapnav::hal
