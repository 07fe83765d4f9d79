#include "engine/util/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <fstream>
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

void WriteTextAtomically(const std::filesystem::path& path, const std::string& text) {
  WriteFileAtomically(path, [&text](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot open '" + tmp.string() + "' for writing");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.flush();
    // Check after flush so a full disk is reported instead of silently renaming a truncated file.
    if (!out) throw std::runtime_error("error writing '" + tmp.string() + "'");
  });
}

}  // namespace haze
