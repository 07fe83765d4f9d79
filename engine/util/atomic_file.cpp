#include "engine/util/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace haze {
namespace {

// Unique within the process (counter) and across processes (pid), so concurrent writers of the same
// target never share a temporary file.
std::filesystem::path TempPathFor(const std::filesystem::path& path) {
  static std::atomic<std::uint64_t> counter{0};
  const std::uint64_t n = counter.fetch_add(1, std::memory_order_relaxed);
  std::filesystem::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(n);
  return tmp;
}

[[noreturn]] void WriteError(const char* what, const std::filesystem::path& path, int error) {
  throw std::runtime_error(std::string(what) + " '" + path.string() + "': " + std::strerror(error));
}

}  // namespace

void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(const std::filesystem::path& tmp)>& write) {
  if (path.empty() || !path.has_filename()) {
    throw std::invalid_argument("WriteFileAtomically: not a file path: '" + path.string() + "'");
  }
  const std::filesystem::path parent = path.parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);

  const std::filesystem::path tmp = TempPathFor(path);
  try {
    write(tmp);
    std::filesystem::rename(tmp, path);
  } catch (...) {
    std::error_code ignored;  // Best effort: the original exception is the one worth reporting.
    std::filesystem::remove(tmp, ignored);
    throw;
  }
}

void WriteBytesAtomically(const std::filesystem::path& path, std::initializer_list<std::string_view> parts) {
  WriteFileAtomically(path, [&](const std::filesystem::path& tmp) {
    // Plain write(2) rather than a stream: each error comes with its errno, and a short write is retried
    // until the disk is full, which then fails here instead of renaming a truncated file into place.
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) WriteError("cannot create", path, errno);
    for (const std::string_view part : parts) {
      for (size_t done = 0; done < part.size();) {
        const ssize_t n = ::write(fd, part.data() + done, part.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
          const int error = n < 0 ? errno : EIO;
          ::close(fd);
          WriteError("cannot write", path, error);
        }
        done += size_t(n);
      }
    }
    // close() can report a deferred write error (NFS, quotas): it counts as one.
    if (::close(fd) != 0 && errno != EINTR) WriteError("cannot write", path, errno);
  });
}

void WriteTextAtomically(const std::filesystem::path& path, const std::string& text) {
  WriteBytesAtomically(path, {text});
}

}  // namespace haze
