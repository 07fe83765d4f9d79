// Two results directories hold the same experiment outcome: every layer of
// every job image bit for bit, and every final and pass-checkpoint metric.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/film/image_io.h"

namespace haze::test {

inline nlohmann::json ReadJson(const std::filesystem::path& path) {
  nlohmann::json j;
  std::ifstream(path) >> j;
  return j;
}

inline void ExpectSameResults(const std::filesystem::path& a, const std::filesystem::path& b) {
  const nlohmann::json ra = ReadJson(a / "results.json"), rb = ReadJson(b / "results.json");
  ASSERT_EQ(ra["jobs"].size(), rb["jobs"].size());
  for (size_t j = 0; j < ra["jobs"].size(); ++j) {
    const nlohmann::json &ja = ra["jobs"][j], &jb = rb["jobs"][j];
    SCOPED_TRACE(ja["id"].get<std::string>());
    EXPECT_EQ(jb["status"], "done");
    EXPECT_EQ(ja["passes"], jb["passes"]);
    const ImageFile ia = ReadExr(a / ja["image"].get<std::string>());
    const ImageFile ib = ReadExr(b / jb["image"].get<std::string>());
    ASSERT_EQ(ia.layers.size(), ib.layers.size());
    for (size_t l = 0; l < ia.layers.size(); ++l) {
      EXPECT_EQ(ia.layers[l].name, ib.layers[l].name);
      EXPECT_TRUE(ia.layers[l].rgb == ib.layers[l].rgb) << "layer " << ia.layers[l].name << " differs";
    }
    EXPECT_EQ(ja["final"]["metrics"], jb["final"]["metrics"]);
    ASSERT_EQ(ja["checkpoints"].size(), jb["checkpoints"].size());
    for (size_t c = 0; c < ja["checkpoints"].size(); ++c) {
      EXPECT_EQ(ja["checkpoints"][c]["passes"], jb["checkpoints"][c]["passes"]);
      EXPECT_EQ(ja["checkpoints"][c]["metrics"], jb["checkpoints"][c]["metrics"]);
    }
  }
}

}  // namespace haze::test
