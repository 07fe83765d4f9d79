#pragma once

#include <filesystem>
#include <functional>
#include <string>

namespace haze {

// Writes `path` so that readers only ever see the old file or the complete new one: `write` fills a
// temporary file in the same directory (same filesystem, so rename is atomic), which then replaces
// the target. Parent directories are created. If `write` throws, the temporary file is removed, the
// target is left untouched and the exception propagates.
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(const std::filesystem::path& tmp)>& write);

// Atomically replaces `path` with `text` (written verbatim, binary mode).
void WriteTextAtomically(const std::filesystem::path& path, const std::string& text);

}  // namespace haze
