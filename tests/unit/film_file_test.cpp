// Film files: the exact state round-trips; damage is an error naming the file.
#include "engine/film/film_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include "engine/util/hash.h"

namespace haze {
namespace {

namespace fs = std::filesystem;

Film SomeFilm(std::vector<std::string> extras = {}) {
  const FilmLayout layout(4, 3, 2, true, std::move(extras));
  Film film(layout);
  std::mt19937 rng(2);
  std::exponential_distribution<double> value(0.1);
  for (int p = 0; p < 5; ++p) {
    PassImage pass(layout);
    const int extra = layout.num_extra_layers() ? p % layout.num_extra_layers() : -1;
    for (int px = 0; px < layout.num_pixels(); px += 2)
      pass.AddContribution(px, p % 3, RGB(value(rng)), extra);
    pass.AddTableContribution(1, RGB(value(rng), 0, -1), extra);
    film.AddPass(pass);
  }
  return film;
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The file with its header's layout edited (the header checksum redone, so
// only the edit is wrong with it).
std::string WithLayout(const std::string& bytes, const std::function<void(nlohmann::json&)>& edit) {
  const size_t start = std::string(kFilmFileMagic).size(), end = bytes.find('\n', start);
  nlohmann::json header = nlohmann::json::parse(bytes.substr(start, end - start));
  edit(header["layout"]);
  header.erase("header_xxh64");
  header["header_xxh64"] = Hex64(Xxh64(header.dump()));
  return bytes.substr(0, start) + header.dump() + bytes.substr(end);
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

TEST_F(FilmFileTest, RoundTripsExtraLayers) {
  const std::vector<std::string> extras = {"upbp.bpt", "upbp.surf", "upbp.bb1d"};
  const Film film = SomeFilm(extras);
  ASSERT_GT(film.Mean(film.layout().ExtraLayer(2), 0).r, 0);  // not vacuous: the extras hold values
  const fs::path path = dir_ / "extras.hzf";
  WriteFilmFile(path, film, nlohmann::json::object());
  const FilmFile back = ReadFilmFile(path);
  EXPECT_TRUE(back.film.SameState(film));
  EXPECT_EQ(back.film.layout().extra_layers(), extras);
  EXPECT_EQ(back.film.layout().LayerName(back.film.layout().ExtraLayer(1)), "upbp.surf");
  // The same sums under other names are another film.
  EXPECT_FALSE(back.film.SameState(SomeFilm({"upbp.bpt", "upbp.surf", "upbp.pp3d"})));
}

TEST_F(FilmFileTest, HeadersWithoutExtraLayersStillRead) {
  // A shard's film written before extra layers existed.
  const FilmFile stored = ReadFilmFile(fs::path(HAZE_SOURCE_DIR) / "tests/data/films/volpath-16x12.hzf");
  EXPECT_EQ(stored.film.layout(), FilmLayout(16, 12, 3));
  EXPECT_GT(stored.film.passes(), 0);
  // And one of today's films with the key taken out.
  const Film film = SomeFilm();
  const fs::path path = dir_ / "new.hzf", old = dir_ / "old.hzf";
  WriteFilmFile(path, film, nlohmann::json::object());
  const std::string bytes = ReadBytes(path);
  ASSERT_NE(bytes.find("\"extra_layers\":[]"), std::string::npos);
  std::ofstream(old, std::ios::binary)
      << WithLayout(bytes, [](nlohmann::json& l) { l.erase("extra_layers"); });
  ASSERT_EQ(ReadBytes(old).find("extra_layers"), std::string::npos);
  EXPECT_TRUE(ReadFilmFile(old).film.SameState(film));
}

TEST_F(FilmFileTest, MalformedExtraLayersAreRefusedByNameAndKey) {
  const fs::path path = dir_ / "c.hzf";
  WriteFilmFile(path, SomeFilm({"upbp.bpt"}), nlohmann::json::object());
  const std::string bytes = ReadBytes(path);
  std::vector<std::string> many;
  for (int k = 0; k < 65; ++k) many.push_back(std::string("x").append(std::to_string(k)));
  for (const nlohmann::json& value :
       {nlohmann::json("upbp.bpt"), nlohmann::json::array({1}), nlohmann::json::array({"Upbp.bpt"}),
        nlohmann::json::array({"color"}), nlohmann::json(many), nlohmann::json(nullptr)}) {
    const fs::path bad = dir_ / "bad.hzf";
    std::ofstream(bad, std::ios::binary)
        << WithLayout(bytes, [&](nlohmann::json& l) { l["extra_layers"] = value; });
    try {
      ReadFilmFile(bad);
      ADD_FAILURE() << "extra_layers " << value.dump() << " was read";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("\"extra_layers\""), std::string::npos) << e.what();
    }
  }
  // Well-formed names of another count: the payload does not fit them.
  const fs::path other = dir_ / "other.hzf";
  std::ofstream(other, std::ios::binary) << WithLayout(bytes, [](nlohmann::json& l) {
    l["extra_layers"] = {"upbp.bpt", "upbp.surf"};
  });
  EXPECT_THROW(ReadFilmFile(other), std::runtime_error);
}

TEST_F(FilmFileTest, FilmsWithOtherExtraLayersDoNotMerge) {
  const fs::path a = dir_ / "a.hzf", b = dir_ / "b.hzf";
  WriteFilmFile(a, SomeFilm({"upbp.bpt"}), nlohmann::json::object());
  WriteFilmFile(b, SomeFilm({"upbp.surf"}), nlohmann::json::object());
  Film film = ReadFilmFile(a).film;
  EXPECT_THROW(film.Merge(ReadFilmFile(b).film), std::invalid_argument);
  film.Merge(ReadFilmFile(a).film);  // the same layout merges
  EXPECT_EQ(film.passes(), 10);
}

TEST_F(FilmFileTest, TruncatedOrFlippedFilesAreRefusedByName) {
  const fs::path path = dir_ / "b.hzf";
  WriteFilmFile(path, SomeFilm(), nlohmann::json::object());
  const std::string bytes = ReadBytes(path);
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
