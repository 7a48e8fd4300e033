#include "isolated_read.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>

#include "lapnav/core/sentence.hpp"
#include "volume_formats.hpp"

namespace lapnav::io::detail {
namespace {

// The pipe's wire format: a flag (1 volume, 0 error), then fields in order, each string and
// byte block as a 64-bit length and its bytes, each number in native form (one host).
class Writer {
 public:
  explicit Writer(int fd) : fd_(fd) {}
  bool bytes(const void* p, std::size_t n) {
    const char* c = static_cast<const char*>(p);
    while (n > 0) {
      const ssize_t w = ::write(fd_, c, n);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) return false;
      c += w;
      n -= static_cast<std::size_t>(w);
    }
    return true;
  }
  template <class T>
  bool value(const T& v) {
    return bytes(&v, sizeof v);
  }
  bool block(const void* p, std::uint64_t n) { return value(n) && bytes(p, n); }
  bool text(const std::string& s) { return block(s.data(), s.size()); }

 private:
  int fd_;
};

// Reads until a deadline; expired() says whether a read failed because it passed.
class Reader {
 public:
  Reader(int fd, std::chrono::steady_clock::time_point deadline) : fd_(fd), deadline_(deadline) {}
  bool bytes(void* p, std::size_t n) {
    char* c = static_cast<char*>(p);
    while (n > 0) {
      if (!wait_readable()) return false;
      const ssize_t r = ::read(fd_, c, n);
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) return false;
      c += r;
      n -= static_cast<std::size_t>(r);
    }
    return true;
  }
  template <class T>
  bool value(T& v) {
    return bytes(&v, sizeof v);
  }
  template <class Container>
  bool block(Container& c, std::uint64_t limit) {
    std::uint64_t n = 0;
    if (!value(n) || n > limit || n % sizeof(typename Container::value_type)) return false;
    c.resize(n / sizeof(typename Container::value_type));
    return bytes(c.data(), n);
  }
  bool text(std::string& s) { return block(s, 1 << 20); }
  bool expired() const { return expired_; }

 private:
  bool wait_readable() {
    for (;;) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline_ - std::chrono::steady_clock::now());
      pollfd p{fd_, POLLIN, 0};
      const int ready =
          left.count() > 0 ? ::poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), 1 << 30))) : 0;
      if (ready > 0) return true;
      if (ready < 0 && errno == EINTR) continue;
      expired_ = ready == 0;
      return false;
    }
  }
  int fd_;
  std::chrono::steady_clock::time_point deadline_;
  bool expired_ = false;
};

bool send(Writer& w, const core::Result<VolumeFile>& r) {
  if (!r) return w.value(char{0}) && w.value(r.error().kind) && w.text(r.error().message);
  const VolumeFile& f = r.value();
  const core::VolumeGeometry& g = f.volume.geometry;
  bool ok = w.value(char{1}) && w.value(g.size) && w.value(g.spacing_mm) && w.value(g.origin_mm) &&
            w.value(g.direction) && w.value(f.volume.type) && w.text(f.volume.units) && w.text(f.format) &&
            w.text(f.description) && w.value(static_cast<std::uint64_t>(f.warnings.size()));
  for (const auto& warning : f.warnings) ok = ok && w.text(warning);
  return ok && w.block(f.volume.data.data(), f.volume.data.size());
}

std::optional<core::Result<VolumeFile>> receive(Reader& r) {
  char flag = 0;
  if (!r.value(flag)) return std::nullopt;
  if (flag == 0) {
    core::Error e{};
    if (!r.value(e.kind) || !r.text(e.message)) return std::nullopt;
    return core::Result<VolumeFile>(e);
  }
  VolumeFile f;
  core::VolumeGeometry& g = f.volume.geometry;
  std::uint64_t warnings = 0;
  if (!r.value(g.size) || !r.value(g.spacing_mm) || !r.value(g.origin_mm) || !r.value(g.direction) ||
      !r.value(f.volume.type) || !r.text(f.volume.units) || !r.text(f.format) || !r.text(f.description) ||
      !r.value(warnings) || warnings > 1000)
    return std::nullopt;
  f.warnings.resize(warnings);
  for (auto& warning : f.warnings)
    if (!r.text(warning)) return std::nullopt;
  if (!r.block(f.volume.data, core::VolumeGeometry::max_voxels * 4ull)) return std::nullopt;
  return core::Result<VolumeFile>(std::move(f));
}

}  // namespace

core::Result<VolumeFile> read_in_child(const std::string& path, const std::function<core::Result<VolumeFile>()>& read,
                                       double time_limit_s) {
  if (!(time_limit_s > 0) || !std::isfinite(time_limit_s))
    return core::invalid(path, "cannot be read: the read's time limit must be positive");
  int fds[2];
  if (::pipe(fds) != 0) return core::invalid(path, std::string("cannot be read: pipe: ") + std::strerror(errno));
  const pid_t child = ::fork();
  if (child < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    return core::invalid(path, std::string("cannot be read: fork: ") + std::strerror(errno));
  }
  if (child == 0) {
    // A fault in the library ends the child plainly, whatever handlers the parent installed.
    for (const int signal : {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL}) std::signal(signal, SIG_DFL);
    // The libraries' own messages (MetaIO's, nifticlib's, GDCM's assertion) would stand beside
    // the one sentence lapnav prints for a refused file.
    if (const int null = ::open("/dev/null", O_WRONLY); null >= 0) {
      ::dup2(null, STDOUT_FILENO);
      ::dup2(null, STDERR_FILENO);
    }
    ::close(fds[0]);
    Writer w(fds[1]);
    const bool sent = send(w, read());
    ::_exit(sent ? 0 : 1);  // no destructors, no atexit: the parent owns those
  }
  ::close(fds[1]);
  Reader r(fds[0], std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                          std::chrono::duration<double>(time_limit_s)));
  std::optional<core::Result<VolumeFile>> result = receive(r);
  ::close(fds[0]);
  if (r.expired()) ::kill(child, SIGKILL);
  int status = 0;
  while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }
  if (r.expired())
    return core::invalid(
        path, core::sentence("is probably corrupt: reading it took longer than %g s and was given up (a corrupt "
                             "length makes the format library allocate gigabytes)",
                             time_limit_s));
  if (WIFSIGNALED(status))
    return core::invalid(
        path, "is corrupt: the format library reading it stopped (" + std::string(strsignal(WTERMSIG(status))) + ")");
  if (!result) return core::invalid(path, "cannot be read: the reader's result did not arrive");
  return std::move(*result);
}

}  // namespace lapnav::io::detail
