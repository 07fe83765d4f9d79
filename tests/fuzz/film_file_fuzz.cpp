// libFuzzer target: the film-file reader (.hzf bytes from a shard -> a
// verified Film). Damage of any kind must be an exception naming the file,
// never a crash, an out-of-bounds read, or a huge allocation trusted from
// the header.
#include "engine/film/film_file.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = haze::fuzz::WriteInput(data, size, ".hzf");
  try {
    haze::ReadFilmFileMeta(path);
    const haze::FilmFile f = haze::ReadFilmFile(path);
    f.film.ToImageLayers();
  } catch (const std::exception&) {
  }
  return 0;
}
