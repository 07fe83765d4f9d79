#pragma once

#include <filesystem>
#include <functional>
#include <initializer_list>
#include <string>
#include <string_view>

namespace haze {

// Writes `path` so that readers only ever see the old file or the complete new one: `write` fills a
// temporary file in the same directory (same filesystem, so rename is atomic), which then replaces
// the target. Parent directories are created. If `write` throws, the temporary file is removed, the
// target is left untouched and the exception propagates.
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(const std::filesystem::path& tmp)>& write);

// Atomically replaces `path` with `parts`, one after another (written verbatim, binary mode). Every
// failure, a full disk or a short write included, throws std::runtime_error naming `path` and the reason,
// e.g. "cannot write '/out/results.json': No space left on device"; `path` is then left untouched.
void WriteBytesAtomically(const std::filesystem::path& path, std::initializer_list<std::string_view> parts);

// Atomically replaces `path` with `text` (written verbatim, binary mode), as WriteBytesAtomically.
void WriteTextAtomically(const std::filesystem::path& path, const std::string& text);

}  // namespace haze
