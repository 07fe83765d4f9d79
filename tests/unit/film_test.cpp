// The film's accounting of what it leaves out: NaN and infinite
// contributions are counted per pass and per film, never added. Its layers:
// names and indices, extra layers and what a contribution adds to.
#include "engine/film/film.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace haze {
namespace {

TEST(Film, DiscardsAndCountsNonFiniteContributions) {
  const FilmLayout layout(2, 2, 3);
  PassImage pass(layout);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  pass.AddContribution(0, 1, RGB(1, 2, 3));
  pass.AddContribution(0, 1, RGB(nan, 0, 0));
  pass.AddContribution(3, 2, RGB(0, inf, 0));
  pass.AddContribution(3, 2, RGB(0.5));
  EXPECT_EQ(pass.Discarded(), 2);
  Film film(layout);
  film.AddPass(pass);
  EXPECT_EQ(film.discarded(), 2);
  EXPECT_EQ(film.Mean(kColorLayer, 0), RGB(1, 2, 3));
  EXPECT_EQ(film.Mean(layout.OrderLayer(2), 3), RGB(0.5));
  pass.Clear();
  EXPECT_EQ(pass.Discarded(), 0);
  film.AddPass(pass);
  Film other(layout);
  other.AddPass(pass);
  other.Merge(film);
  EXPECT_EQ(other.discarded(), 2);
  EXPECT_EQ(other.passes(), 3);
}

std::vector<std::string> Names(const FilmLayout& layout) {
  std::vector<std::string> names;
  for (int l = 0; l < layout.num_layers(); ++l) names.push_back(layout.LayerName(l));
  return names;
}

// The layers (and their pixels) of a pass that hold anything.
std::vector<std::pair<int, int>> NonZero(const PassImage& pass) {
  std::vector<std::pair<int, int>> out;
  const FilmLayout& layout = pass.layout();
  for (int l = 0; l < layout.num_layers(); ++l)
    for (int p = 0; p < layout.num_pixels(); ++p) {
      const float* v = pass.Layer(l) + size_t(p) * 3;
      if (v[0] != 0 || v[1] != 0 || v[2] != 0) out.emplace_back(l, p);
    }
  return out;
}

using Hits = std::vector<std::pair<int, int>>;

TEST(FilmLayout, ExtraLayersComeLastWithAndWithoutMs) {
  const std::vector<std::string> extras = {"upbp.bpt", "upbp.pp3d"};
  const FilmLayout plain(4, 3, 2, false, extras);
  EXPECT_EQ(Names(plain), (std::vector<std::string>{"color", "order.0", "order.1", "order.2plus", "upbp.bpt",
                                                    "upbp.pp3d"}));
  EXPECT_EQ(plain.num_layers(), 6);
  EXPECT_EQ(plain.num_extra_layers(), 2);
  EXPECT_EQ(plain.ExtraLayer(0), 4);
  EXPECT_EQ(plain.ExtraLayer(1), 5);
  EXPECT_EQ(plain.MsLayer(), -1);
  EXPECT_EQ(plain.extra_layers(), extras);

  const FilmLayout ms(4, 3, 2, true, extras);
  EXPECT_EQ(Names(ms), (std::vector<std::string>{"color", "order.0", "order.1", "order.2plus", "ms",
                                                 "upbp.bpt", "upbp.pp3d"}));
  EXPECT_EQ(ms.MsLayer(), 4);
  EXPECT_EQ(ms.ExtraLayer(0), 5);
  EXPECT_EQ(ms.ExtraLayer(1), 6);
  EXPECT_EQ(ms.num_layers(), 7);
  EXPECT_THROW(ms.LayerName(7), std::out_of_range);
  EXPECT_THROW(ms.LayerName(-1), std::out_of_range);

  // Without extras nothing moves.
  const FilmLayout none(4, 3, 3, true);
  EXPECT_EQ(none.num_layers(), 6);
  EXPECT_EQ(none.num_extra_layers(), 0);
  EXPECT_EQ(none.ExtraLayer(0), none.num_layers());
  EXPECT_EQ(Names(none),
            (std::vector<std::string>{"color", "order.0", "order.1", "order.2", "order.3plus", "ms"}));

  // The image layers: every layer by name, then variance.
  std::vector<std::string> image;
  for (const ImageLayer& l : Film(ms).ToImageLayers()) image.push_back(l.name);
  std::vector<std::string> expected = Names(ms);
  expected.push_back("variance");
  EXPECT_EQ(image, expected);
}

TEST(FilmLayout, RefusesBadExtraLayerNames) {
  for (const std::string bad : {"", "Upbp", "upbp bpt", "upbp-bpt", "upbp/bpt", "color", "ms", "variance",
                                "order.0", "order.3plus", "order.x"}) {
    try {
      FilmLayout(2, 2, 3, false, {"upbp.bpt", bad});
      ADD_FAILURE() << "accepted extra layer \"" << bad << "\"";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("extra layer"), std::string::npos) << e.what();
      if (!bad.empty()) {
        EXPECT_NE(std::string(e.what()).find("\"" + bad + "\""), std::string::npos) << e.what();
      }
    }
  }
  EXPECT_THROW(FilmLayout(2, 2, 3, true, {"upbp.bpt", "upbp.bpt"}), std::invalid_argument);
  EXPECT_NO_THROW(FilmLayout(2, 2, 3, true, {"upbp.bb1d", "a_0.9", "order", "orders.1", "msx"}));
}

TEST(FilmLayout, EqualityIncludesTheExtras) {
  const FilmLayout a(2, 2, 3, true, {"x", "y"});
  EXPECT_EQ(a, FilmLayout(2, 2, 3, true, {"x", "y"}));
  EXPECT_NE(a, FilmLayout(2, 2, 3, true, {"y", "x"}));
  EXPECT_NE(a, FilmLayout(2, 2, 3, true, {"x"}));
  EXPECT_NE(a, FilmLayout(2, 2, 3, true));
  EXPECT_NE(a, FilmLayout(2, 2, 3, false, {"x", "y"}));
  EXPECT_NE(a, FilmLayout(1, 4, 3, true, {"x", "y"}));
}

TEST(PassImage, ContributionWithAnExtraAddsToColorItsOrderAndThatExtraOnly) {
  const FilmLayout layout(3, 2, 2, true, {"upbp.bpt", "upbp.surf", "upbp.pp3d"});
  PassImage pass(layout);
  pass.AddContribution(4, 1, RGB(1, 2, 3), 1);
  EXPECT_EQ(NonZero(pass), (Hits{{kColorLayer, 4}, {layout.OrderLayer(1), 4}, {layout.ExtraLayer(1), 4}}));
  const float* extra = pass.Layer(layout.ExtraLayer(1)) + 4 * 3;
  EXPECT_EQ(RGB(extra[0], extra[1], extra[2]), RGB(1, 2, 3));
  pass.Clear();
  pass.AddContribution(2, 7, RGB(0.5), 2);  // order 7: the order.2plus bucket
  EXPECT_EQ(NonZero(pass), (Hits{{kColorLayer, 2}, {layout.OrderLayer(2), 2}, {layout.ExtraLayer(2), 2}}));
  pass.Clear();
  pass.AddContribution(2, 0, RGB(0.5), -1);  // no extra
  EXPECT_EQ(NonZero(pass), (Hits{{kColorLayer, 2}, {layout.OrderLayer(0), 2}}));
  pass.Clear();
  pass.AddTableContribution(5, RGB(0.25), 0);
  EXPECT_EQ(NonZero(pass), (Hits{{kColorLayer, 5}, {layout.MsLayer(), 5}, {layout.ExtraLayer(0), 5}}));
  pass.Clear();
  pass.AddTableContribution(5, RGB(0.25));
  EXPECT_EQ(NonZero(pass), (Hits{{kColorLayer, 5}, {layout.MsLayer(), 5}}));

  // Through the film: the extra's mean is what was added to it.
  pass.Clear();
  pass.AddContribution(0, 0, RGB(2), 0);
  pass.AddContribution(0, 1, RGB(3), 1);
  Film film(layout);
  film.AddPass(pass);
  EXPECT_EQ(film.Mean(kColorLayer, 0), RGB(5));
  EXPECT_EQ(film.Mean(layout.ExtraLayer(0), 0), RGB(2));
  EXPECT_EQ(film.Mean(layout.ExtraLayer(1), 0), RGB(3));
  EXPECT_EQ(film.Mean(layout.ExtraLayer(2), 0), RGB(0));
}

TEST(PassImage, NonFiniteContributionWithAnExtraIsDiscardedOnce) {
  const FilmLayout layout(2, 2, 3, true, {"upbp.bpt"});
  PassImage pass(layout);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  pass.AddContribution(1, 2, RGB(nan, 1, 1), 0);
  EXPECT_EQ(pass.Discarded(), 1);
  pass.AddTableContribution(3, RGB(1, -inf, 1), 0);
  EXPECT_EQ(pass.Discarded(), 2);
  EXPECT_TRUE(NonZero(pass).empty());
  Film film(layout);
  film.AddPass(pass);
  EXPECT_EQ(film.discarded(), 2);
}

TEST(Film, MergeRefusesDifferentExtraLayers) {
  const Film a(FilmLayout(2, 2, 3, false, {"upbp.bpt"})), b(FilmLayout(2, 2, 3, false, {"upbp.surf"}));
  Film c(FilmLayout(2, 2, 3, false, {"upbp.bpt"}));
  try {
    c.Merge(b);
    ADD_FAILURE() << "merged films of different extra layers";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("upbp.surf"), std::string::npos) << e.what();
  }
  // Same layer count, other layers: an ms layer is no extra.
  EXPECT_THROW(c.Merge(Film(FilmLayout(2, 2, 3, true))), std::invalid_argument);
  EXPECT_THROW(c.Merge(Film(FilmLayout(2, 2, 3))), std::invalid_argument);
  EXPECT_FALSE(a.SameState(b));
  EXPECT_TRUE(a.SameState(c));
  c.Merge(a);
  EXPECT_EQ(c.passes(), 0);
}

}  // namespace
}  // namespace haze
