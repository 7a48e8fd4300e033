#include "lapnav/hal/realtime.hpp"

#include <fcntl.h>
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdint>
#include <cstring>

namespace lapnav::hal {
namespace {
std::string thread_line(const ThreadSpec& spec, const std::string& what) {
  return std::string(spec.name) + ": " + what;
}
}  // namespace

void setup_this_thread(const ThreadSpec& spec, RealtimeReport& report) {
  pthread_setname_np(pthread_self(), spec.name);
  if (spec.fifo_priority > 0) {
    sched_param p{};
    p.sched_priority = spec.fifo_priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    const std::string what = "SCHED_FIFO priority " + std::to_string(spec.fifo_priority);
    if (rc == 0)
      report.applied.push_back(thread_line(spec, what));
    else
      report.refused.push_back(thread_line(spec, what + " not permitted (" + std::strerror(rc) + ")"));
  }
  if (spec.cpu >= 0) {
    const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    const std::string what = "pinned to CPU " + std::to_string(spec.cpu);
    if (spec.cpu >= cpus) {
      report.refused.push_back(
          thread_line(spec, what + " not applied: the machine has " + std::to_string(cpus) + " CPUs"));
      return;
    }
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<unsigned>(spec.cpu), &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (rc == 0)
      report.applied.push_back(thread_line(spec, what));
    else
      report.refused.push_back(thread_line(spec, what + " refused (" + std::strerror(rc) + ")"));
  }
}

void reserve_heap(std::size_t pad_bytes, std::size_t mmap_bytes, RealtimeReport& report) {
  const auto as_int = [](std::size_t bytes) { return static_cast<int>(std::min<std::size_t>(bytes, INT_MAX)); };
  const std::string what = "one malloc arena, grown " + std::to_string(pad_bytes >> 20) + " MiB at a time";
  if (mallopt(M_ARENA_MAX, 1) == 1 && mallopt(M_TOP_PAD, as_int(pad_bytes)) == 1 &&
      mallopt(M_MMAP_THRESHOLD, as_int(mmap_bytes)) == 1)
    report.applied.push_back("heap: " + what);
  else
    report.refused.push_back("heap: " + what +
                             ": refused by this allocator (not glibc's malloc), so the heap may creep");
}

ProcessRealtime::ProcessRealtime(bool lock_memory, bool hold_dma_latency, RealtimeReport& report) {
  if (lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      locked_ = true;
      report.applied.push_back("memory locked (mlockall)");
    } else {
      report.refused.push_back(std::string("mlockall not permitted (") + std::strerror(errno) +
                               "): memory may be paged");
    }
  }
  if (!hold_dma_latency) return;
  dma_latency_fd_ = ::open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
  const std::int32_t zero_us = 0;
  if (dma_latency_fd_ >= 0 && ::write(dma_latency_fd_, &zero_us, sizeof zero_us) == sizeof zero_us) {
    report.applied.push_back("/dev/cpu_dma_latency held at 0 us");
  } else {
    report.refused.push_back(std::string("/dev/cpu_dma_latency not held (") + std::strerror(errno) +
                             "): CPUs may sleep deeply");
    if (dma_latency_fd_ >= 0) ::close(dma_latency_fd_);
    dma_latency_fd_ = -1;
  }
}

ProcessRealtime::~ProcessRealtime() {
  if (dma_latency_fd_ >= 0) ::close(dma_latency_fd_);  // closing ends the request
  if (locked_) munlockall();
}

}  // namespace lapnav::hal
