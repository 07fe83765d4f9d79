// Film files: the exact state round-trips; damage is an error naming the file.
#include "engine/film/film_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

namespace haze {
namespace {

namespace fs = std::filesystem;

Film SomeFilm() {
  const FilmLayout layout(4, 3, 2, true);
  Film film(layout);
  std::mt19937 rng(2);
  std::exponential_distribution<double> value(0.1);
  for (int p = 0; p < 5; ++p) {
    PassImage pass(layout);
    for (int px = 0; px < layout.num_pixels(); px += 2) pass.AddContribution(px, p % 3, RGB(value(rng)));
    pass.AddTableContribution(1, RGB(value(rng), 0, -1));
    film.AddPass(pass);
  }
  return film;
}

class FilmFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("haze_film_file_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(FilmFileTest, RoundTripsTheExactStateAndMeta) {
  const Film film = SomeFilm();
  const fs::path path = dir_ / "a.hzf";
  WriteFilmFile(path, film, {{"job", "x"}, {"first_pass", 7}});
  const FilmFile back = ReadFilmFile(path);
  EXPECT_TRUE(back.film.SameState(film));
  EXPECT_EQ(back.meta["job"], "x");
  EXPECT_EQ(ReadFilmFileMeta(path)["first_pass"], 7);
}

TEST_F(FilmFileTest, TruncatedOrFlippedFilesAreRefusedByName) {
  const fs::path path = dir_ / "b.hzf";
  WriteFilmFile(path, SomeFilm(), nlohmann::json::object());
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto expect_refused = [&](const std::string& content, const std::string& what) {
    const fs::path bad = dir_ / "bad.hzf";
    std::ofstream(bad, std::ios::binary) << content;
    try {
      ReadFilmFile(bad);
      ADD_FAILURE() << what << " was read";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
    }
  };
  expect_refused(bytes.substr(0, bytes.size() - 10), "a truncated file");
  std::string flipped = bytes;
  flipped[flipped.size() - 5] ^= 0x10;
  expect_refused(flipped, "a flipped payload byte");
  std::string header = bytes;
  header[header.find("\"passes\":5") + 9] = '6';
  expect_refused(header, "an edited header");
  expect_refused("HAZEMST1\n{}\n", "another format");
}

}  // namespace
}  // namespace haze
