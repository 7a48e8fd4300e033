#include "lapnav/hal/realtime.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>

namespace lapnav::hal {
namespace {
std::string thread_line(const ThreadSpec& spec, const std::string& what) { return std::string(spec.name) + ": " + what; }
}  // namespace

void setup_this_thread(const ThreadSpec& spec, RealtimeReport& report) {
  pthread_setname_np(pthread_self(), spec.name);
  if (spec.fifo_priority > 0) {
    sched_param p{};
    p.sched_priority = spec.fifo_priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    const std::string what = "SCHED_FIFO priority " + std::to_string(spec.fifo_priority);
    if (rc == 0) report.applied.push_back(thread_line(spec, what));
    else report.refused.push_back(thread_line(spec, what + " not permitted (" + std::strerror(rc) + ")"));
  }
  if (spec.cpu >= 0) {
    const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    const std::string what = "pinned to CPU " + std::to_string(spec.cpu);
    if (spec.cpu >= cpus) {
      report.refused.push_back(thread_line(spec, what + " not applied: the machine has " + std::to_string(cpus) + " CPUs"));
      return;
    }
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<unsigned>(spec.cpu), &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (rc == 0) report.applied.push_back(thread_line(spec, what));
    else report.refused.push_back(thread_line(spec, what + " refused (" + std::strerror(rc) + ")"));
  }
}

ProcessRealtime::ProcessRealtime(RealtimeReport& report) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    locked_ = true;
    report.applied.push_back("memory locked (mlockall)");
  } else {
    report.refused.push_back(std::string("mlockall not permitted (") + std::strerror(errno) + "): memory may be paged");
  }
  dma_latency_fd_ = ::open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
  const std::int32_t zero_us = 0;
  if (dma_latency_fd_ >= 0 && ::write(dma_latency_fd_, &zero_us, sizeof zero_us) == sizeof zero_us) {
    report.applied.push_back("/dev/cpu_dma_latency held at 0 us");
  } else {
    report.refused.push_back(std::string("/dev/cpu_dma_latency not held (") + std::strerror(errno) + "): CPUs may sleep deeply");
    if (dma_latency_fd_ >= 0) ::close(dma_latency_fd_);
    dma_latency_fd_ = -1;
  }
}

ProcessRealtime::~ProcessRealtime() {
  if (dma_latency_fd_ >= 0) ::close(dma_latency_fd_);  // closing ends the request
  if (locked_) munlockall();
}

}  // namespace lapnav::hal
