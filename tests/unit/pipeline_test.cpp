// The flow-graph pipeline: budgets, pass order, light-pass stage, errors,
// cancellation, checkpoints. A small test integrator writes the pass index
// into the film, so the accumulated sums reveal exactly which passes ran.
#include <atomic>
#include <mutex>
#include <set>
#include <stdexcept>

#include <gtest/gtest.h>

#include "engine/graph/pipeline.h"

namespace haze {
namespace {

struct Recorded : PassState {
  int64_t light_pass = -1;
};

class PassIndexIntegrator final : public Integrator {
 public:
  PassIndexIntegrator(const Scene& scene, const RenderSettings& settings, bool light_pass,
                      int64_t fail_at = -1)
      : Integrator(scene, settings), light_pass_(light_pass), fail_at_(fail_at) {}

  bool HasLightPass() const override { return light_pass_; }
  std::unique_ptr<PassState> CreatePassState() const override { return std::make_unique<Recorded>(); }
  void LightPass(int64_t pass, PassState* state) const override {
    static_cast<Recorded*>(state)->light_pass = pass;
    std::lock_guard<std::mutex> lock(mutex_);
    light_passes_.insert(pass);
  }
  void RenderTile(const Tile& tile, int64_t pass, const PassState* state, PassImage& image) const override {
    if (pass == fail_at_) throw std::runtime_error("boom at pass " + std::to_string(pass));
    // The light pass of this pass ran before its gather, into this pass's slot.
    if (light_pass_ && static_cast<const Recorded*>(state)->light_pass != pass)
      throw std::logic_error("gather saw another pass's light-pass state");
    for (int y = tile.y0; y < tile.y1; ++y)
      for (int x = tile.x0; x < tile.x1; ++x)
        image.AddContribution(y * settings_.layout.width() + x, 1, RGB(double(pass)));
  }
  std::set<int64_t> light_passes() const { return light_passes_; }

 private:
  bool light_pass_;
  int64_t fail_at_;
  mutable std::mutex mutex_;
  mutable std::set<int64_t> light_passes_;
};

class PipelineTest : public ::testing::Test {
 protected:
  PipelineTest() { settings_.layout = FilmLayout(37, 21, 3); }  // not a multiple of the tile size
  Scene scene_;                                                 // unused by the test integrator
  RenderSettings settings_;
};

TEST_F(PipelineTest, RendersExactlyTheBudgetedPassesInOrder) {
  for (bool light : {false, true}) {
    PassIndexIntegrator integrator(scene_, settings_, light);
    Film film(settings_.layout);
    PipelineOptions options;
    options.budget.passes = 9;
    options.first_pass = 100;
    const PipelineStats stats = RunPipeline(integrator, options, film);
    EXPECT_EQ(stats.passes, 9);
    EXPECT_EQ(film.passes(), 9);
    // Mean of pass indices 100..108 in every pixel, color and order.1 alike.
    for (int p = 0; p < settings_.layout.num_pixels(); ++p) {
      EXPECT_DOUBLE_EQ(film.Mean(kColorLayer, p).r, 104.0);
      EXPECT_DOUBLE_EQ(film.Mean(settings_.layout.OrderLayer(1), p).g, 104.0);
      EXPECT_EQ(film.Mean(settings_.layout.OrderLayer(0), p).r, 0.0);
    }
    if (light) {
      EXPECT_EQ(integrator.light_passes().size(), 9u);
      EXPECT_EQ(*integrator.light_passes().begin(), 100);
    }
  }
}

TEST_F(PipelineTest, ErrorInAPassPropagatesAndStops) {
  PassIndexIntegrator integrator(scene_, settings_, false, 3);
  Film film(settings_.layout);
  PipelineOptions options;
  options.budget.passes = 50;
  EXPECT_THROW(RunPipeline(integrator, options, film), std::runtime_error);
  EXPECT_LE(film.passes(), 4);  // passes after the failure never reach the film
}

TEST_F(PipelineTest, CancelStopsStartingPasses) {
  PassIndexIntegrator integrator(scene_, settings_, false);
  Film film(settings_.layout);
  std::atomic<bool> cancel{true};
  PipelineOptions options;
  options.budget.passes = 1000;
  options.cancel = &cancel;
  const PipelineStats stats = RunPipeline(integrator, options, film);
  EXPECT_TRUE(stats.cancelled);
  EXPECT_EQ(stats.passes, 0);
}

TEST_F(PipelineTest, TimeBudgetRendersAtLeastOnePassAndCheckpoints) {
  PassIndexIntegrator integrator(scene_, settings_, false);
  Film film(settings_.layout);
  PipelineOptions options;
  options.budget.seconds = 0.05;
  options.checkpoint_interval = 1e-9;  // every pass
  int checkpoints = 0;
  int64_t last_seen = 0;
  const PipelineStats stats =
      RunPipeline(integrator, options, film, [&](const Film& f, const PipelineStats& s) {
        ++checkpoints;
        EXPECT_EQ(f.passes(), s.passes);
        EXPECT_GT(s.passes, last_seen);
        last_seen = s.passes;
      });
  EXPECT_GE(stats.passes, 1);
  EXPECT_EQ(checkpoints, stats.checkpoints);
  EXPECT_EQ(int64_t(checkpoints), stats.passes);
  EXPECT_GE(stats.render_seconds, 0.05 - 1e-3);
}

TEST_F(PipelineTest, CheckpointsFollowThePassAndTimeSchedules) {
  PassIndexIntegrator integrator(scene_, settings_, false);
  Film film(settings_.layout);
  PipelineOptions options;
  options.budget.passes = 20;
  options.checkpoint_passes = {1, 2, 4, 8, 16, 32};  // 32 is never reached
  options.checkpoint_seconds = {0.0};                // reached by the first pass, shares its checkpoint
  std::vector<int64_t> seen;
  const PipelineStats stats = RunPipeline(
      integrator, options, film, [&](const Film&, const PipelineStats& s) { seen.push_back(s.passes); });
  EXPECT_EQ(seen, (std::vector<int64_t>{1, 2, 4, 8, 16}));
  EXPECT_EQ(stats.checkpoints, 5);
}

TEST_F(PipelineTest, RefusesAnEmptyBudget) {
  PassIndexIntegrator integrator(scene_, settings_, false);
  Film film(settings_.layout);
  EXPECT_THROW(RunPipeline(integrator, PipelineOptions{}, film), std::invalid_argument);
}

}  // namespace
}  // namespace haze
