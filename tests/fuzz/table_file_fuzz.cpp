// libFuzzer target: the readers of the table cache's files, .hzt tables
// (bytes -> verified MsTable) and half-space gain files (JSON -> verified
// HalfspaceGain). Damage of any kind must be an exception naming the file,
// never a crash, an out-of-bounds read, or a huge allocation trusted from
// the header.
#include "mstables/gain_file.h"
#include "mstables/table_file.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = haze::fuzz::WriteInput(data, size, ".hzt");
  try {
    haze::ReadTableFileInfo(path);
    haze::ReadTableFile(path);
  } catch (const std::exception&) {
  }
  try {
    haze::ReadGainFile(path);
  } catch (const std::exception&) {
  }
  return 0;
}
