#pragma once
// Reading a volume file in a child process. The format libraries trust what they read: Debian's
// GDCM 3.0 keeps its assertions and aborts on some corrupt DICOM meta headers (found by
// tests/fuzz/fuzz_volume_files), and allocates any element length a header claims. A file must
// not take the unit down, so the read runs in a fork()ed child and the volume comes back
// through a pipe; a child that dies is a refused file. Called before the unit starts its
// threads (a volume is loaded when a scene is), as fork() requires. A child that has not
// delivered its result within time_limit_s is killed and the file refused.
#include <functional>

#include "lapnav/io/volume_file.hpp"

namespace lapnav::io::detail {

core::Result<VolumeFile> read_in_child(const std::string& path, const std::function<core::Result<VolumeFile>()>& read,
                                       double time_limit_s);

}  // namespace lapnav::io::detail
