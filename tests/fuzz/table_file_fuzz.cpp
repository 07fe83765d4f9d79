// libFuzzer target: the table-file reader (.hzt bytes -> verified MsTable).
// Damage of any kind must be an exception naming the file, never a crash, an
// out-of-bounds read, or a huge allocation trusted from the header.
#include "mstables/table_file.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = haze::fuzz::WriteInput(data, size, ".hzt");
  try {
    haze::ReadTableFileInfo(path);
    haze::ReadTableFile(path);
  } catch (const std::exception&) {
  }
  return 0;
}
