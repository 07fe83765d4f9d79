// Shared by the libFuzzer targets: the loaders under test read files, so each
// input is written to a private file first (in the process's temp folder).
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <spdlog/spdlog.h>

namespace haze::fuzz {

inline std::string InputPath(const char* extension) {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("haze_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    spdlog::set_level(spdlog::level::off);  // expected warnings would drown the fuzzer's output
    return d;
  }();
  return (dir / (std::string("input") + extension)).string();
}

inline std::string WriteInput(const uint8_t* data, size_t size, const char* extension) {
  const std::string path = InputPath(extension);
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return path;
}

}  // namespace haze::fuzz
