#pragma once
// Real-time setup of the unit's threads (docs/architecture.md "Conventions": threads, priorities and
// rates declared in one table). Each setting is applied when the OS permits it and reported, in
// words, when it does not (an unprivileged run, a laptop, CI): the loop runs either way.
//   SCHED_FIFO at the thread's priority (needs CAP_SYS_NICE or an RLIMIT_RTPRIO, which
//     config/systemd/lapnav.service grants);
//   CPU affinity (a CPU the machine does not have is reported, not applied);
//   mlockall(MCL_CURRENT | MCL_FUTURE), so no page of the process is swapped out or faulted in
//     late (needs RLIMIT_MEMLOCK);
//   /dev/cpu_dma_latency held at 0 us, so no CPU enters a deep idle state while the unit runs;
//   one malloc arena for every thread, grown a fixed pad at a time (the heap reservation of the
//     Linux real-time wiki's "Memory for Real-time Applications"), so that with memory locked
//     the heap's resident size is set once and not crept up, page by page, by fragmentation.
#include <cstddef>
#include <string>
#include <vector>

namespace lapnav::hal {

struct ThreadSpec {
  const char* name;   // at most 15 characters (pthread_setname_np)
  int fifo_priority;  // 1..99; 0: the normal scheduler
  int cpu;            // -1: any
};

// What was applied and what was not, one line each.
struct RealtimeReport {
  std::vector<std::string> applied, refused;
};

// Names the calling thread and applies its spec.
void setup_this_thread(const ThreadSpec& spec, RealtimeReport& report);

// Process-wide, and before a second thread allocates (a GL context starts the driver's threads):
// every thread's malloc from the one main arena, which grows by at least `pad_bytes` at a time,
// and blocks from `mmap_bytes` up mapped on their own (setting the pad turns off glibc's
// moving mmap threshold, whose ceiling is 32 MiB). Refused by ASan's allocator; under TSan's,
// mallopt still reaches glibc and reports success for a heap that is not in use.
void reserve_heap(std::size_t pad_bytes, std::size_t mmap_bytes, RealtimeReport& report);

// Process-wide: mlockall and the DMA latency request, each when asked, held until the object goes.
class ProcessRealtime {
 public:
  ProcessRealtime(bool lock_memory, bool hold_dma_latency, RealtimeReport& report);
  ~ProcessRealtime();
  ProcessRealtime(const ProcessRealtime&) = delete;
  ProcessRealtime& operator=(const ProcessRealtime&) = delete;

 private:
  int dma_latency_fd_ = -1;
  bool locked_ = false;
};

}  // namespace lapnav::hal
