#include "engine/graph/pipeline.h"

#include <sys/resource.h>

#include <chrono>
#include <exception>
#include <mutex>
#include <optional>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/flow_graph.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

namespace haze {

double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * double(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

int64_t AccumulationBlock(const RenderBudget& budget) {
  if (budget.passes <= 0) return 64;
  int64_t block = 1;
  while (block < 64 && block * 2 <= budget.passes / 64) block *= 2;
  return block;
}

namespace {

using Clock = std::chrono::steady_clock;

std::vector<Tile> MakeTiles(const FilmLayout& layout, int tile_size) {
  std::vector<Tile> tiles;
  for (int y = 0; y < layout.height(); y += tile_size)
    for (int x = 0; x < layout.width(); x += tile_size)
      tiles.push_back({x, y, std::min(x + tile_size, layout.width()),
                       std::min(y + tile_size, layout.height()), int(tiles.size())});
  return tiles;
}

// Per in-flight pass storage. Passes leave the graph in index order, so when
// pass k enters, pass k - max_in_flight has left: slot k % max_in_flight is free.
struct Slot {
  explicit Slot(const FilmLayout& layout) : image(layout) {}
  PassImage image;
  std::unique_ptr<PassState> state;
};

class Run {
 public:
  Run(const Integrator& integrator, const PipelineOptions& options, Film& film,
      const CheckpointFn& checkpoint, const ProgressFn& progress)
      : integrator_(integrator),
        options_(options),
        film_(film),
        checkpoint_(checkpoint),
        progress_(progress),
        tiles_(MakeTiles(film.layout(), integrator.settings().tile_size)),
        next_pass_(options.first_pass) {
    const int slots = std::max(1, options.max_in_flight);
    for (int i = 0; i < slots; ++i) {
      slots_.emplace_back(std::make_unique<Slot>(film.layout()));
      slots_.back()->state = integrator.CreatePassState();
    }
  }

  PipelineStats Execute() {
    start_ = Clock::now();
    cpu_start_ = ProcessCpuSeconds();
    last_checkpoint_ = 0;
    using namespace tbb::flow;
    tbb::task_group_context context;
    graph g(context);
    const size_t slots = slots_.size();

    input_node<int64_t> source(g, [this](tbb::flow_control& fc) -> int64_t {
      if (!EmitMore()) {
        fc.stop();
        return 0;
      }
      return next_pass_++;
    });
    limiter_node<int64_t> limiter(g, slots);
    function_node<int64_t, int64_t> gather(g, unlimited, [this](int64_t pass) {
      Guard([&] { Gather(pass); });
      return pass;
    });
    sequencer_node<int64_t> in_order(
        g, [this](const int64_t& pass) { return size_t(pass - options_.first_pass); });
    function_node<int64_t, continue_msg> accumulate(g, serial, [this](int64_t pass) {
      Guard([&] { Accumulate(pass); });
      return continue_msg();
    });

    make_edge(source, limiter);
    std::optional<function_node<int64_t, int64_t>> light_pass;  // only built when the integrator has one
    if (integrator_.HasLightPass()) {
      light_pass.emplace(g, unlimited, [this](int64_t pass) {
        Guard([&] { integrator_.LightPass(pass, SlotOf(pass).state.get()); });
        return pass;
      });
      make_edge(limiter, *light_pass);
      make_edge(*light_pass, gather);
    } else {
      make_edge(limiter, gather);
    }
    make_edge(gather, in_order);
    make_edge(in_order, accumulate);
    make_edge(accumulate, limiter.decrementer());

    source.activate();
    g.wait_for_all();
    if (error_) std::rethrow_exception(error_);
    stats_.cancelled = stats_cancelled_.load();
    stats_.render_seconds = RenderSeconds();
    stats_.cpu_seconds = ProcessCpuSeconds() - cpu_start_ - checkpoint_cpu_.load();
    return stats_;
  }

 private:
  Slot& SlotOf(int64_t pass) { return *slots_[size_t(pass % int64_t(slots_.size()))]; }

  double RenderSeconds() const {
    return std::chrono::duration<double>(Clock::now() - start_).count() - checkpoint_wall_.load();
  }

  bool EmitMore() {
    if (failed_.load()) return false;
    if (options_.cancel && options_.cancel->load()) {
      stats_cancelled_.store(true);
      return false;
    }
    const int64_t emitted = next_pass_ - options_.first_pass;
    if (options_.budget.passes > 0) return emitted < options_.budget.passes;
    if (options_.budget.seconds > 0) return emitted == 0 || RenderSeconds() < options_.budget.seconds;
    if (options_.budget.cpu_seconds > 0)
      return emitted == 0 ||
             ProcessCpuSeconds() - cpu_start_ - checkpoint_cpu_.load() < options_.budget.cpu_seconds;
    return false;
  }

  template <typename F>
  void Guard(F&& body) {
    if (failed_.load()) return;
    try {
      body();
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex_);
      if (!error_) error_ = std::current_exception();
      failed_.store(true);
    }
  }

  void Gather(int64_t pass) {
    Slot& slot = SlotOf(pass);
    slot.image.Clear();
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, tiles_.size(), 1),
        [&](const tbb::blocked_range<size_t>& r) {
          for (size_t i = r.begin(); i != r.end(); ++i)
            integrator_.RenderTile(tiles_[i], pass, slot.state.get(), slot.image);
        },
        tbb::simple_partitioner());
    integrator_.FinishPass(pass, slot.state.get(), slot.image);
  }

  void Accumulate(int64_t pass) {
    if (failed_.load()) return;  // a failed pass never reaches the film
    film_.AddPass(SlotOf(pass).image, pass);
    ++stats_.passes;
    stats_.render_seconds = RenderSeconds();
    stats_.cpu_seconds = ProcessCpuSeconds() - cpu_start_ - checkpoint_cpu_.load();
    stats_.cancelled = stats_cancelled_.load();
    if (progress_) progress_(stats_);
    if (checkpoint_ && CheckpointDue()) {
      const auto t0 = Clock::now();
      const double c0 = ProcessCpuSeconds();
      stats_.cpu_seconds = c0 - cpu_start_ - checkpoint_cpu_.load();
      checkpoint_(film_, stats_);
      ++stats_.checkpoints;
      checkpoint_cpu_.store(checkpoint_cpu_.load() + ProcessCpuSeconds() - c0);
      const double spent = std::chrono::duration<double>(Clock::now() - t0).count();
      checkpoint_wall_.store(checkpoint_wall_.load() + spent);
      stats_.checkpoint_seconds += spent;
      last_checkpoint_ = RenderSeconds();
    }
  }

  // Consumes every scheduled time / pass count reached so far.
  bool CheckpointDue() {
    bool due = options_.checkpoint_interval > 0 &&
               stats_.render_seconds - last_checkpoint_ >= options_.checkpoint_interval;
    const auto& times = options_.checkpoint_seconds;
    while (next_time_ < times.size() && stats_.render_seconds >= times[next_time_]) {
      due = true;
      ++next_time_;
    }
    const auto& counts = options_.checkpoint_passes;
    while (next_count_ < counts.size() && stats_.passes >= counts[next_count_]) {
      due = true;
      ++next_count_;
    }
    return due;
  }

  const Integrator& integrator_;
  const PipelineOptions& options_;
  Film& film_;
  const CheckpointFn& checkpoint_;
  const ProgressFn& progress_;
  std::vector<Tile> tiles_;
  std::vector<std::unique_ptr<Slot>> slots_;
  int64_t next_pass_;
  Clock::time_point start_;
  double cpu_start_ = 0, last_checkpoint_ = 0;
  std::atomic<double> checkpoint_cpu_{0};  // read by the source node (CPU budgets)
  size_t next_time_ = 0, next_count_ = 0;
  std::atomic<double> checkpoint_wall_{0};
  std::atomic<bool> failed_{false}, stats_cancelled_{false};
  std::mutex error_mutex_;
  std::exception_ptr error_;
  PipelineStats stats_;
};

}  // namespace

PipelineStats RunPipeline(const Integrator& integrator, const PipelineOptions& options, Film& film,
                          const CheckpointFn& checkpoint, const ProgressFn& progress) {
  if (options.budget.passes <= 0 && options.budget.seconds <= 0 && options.budget.cpu_seconds <= 0)
    throw std::invalid_argument("render budget must give passes, seconds or CPU seconds");
  Run run(integrator, options, film, checkpoint, progress);
  PipelineStats stats = run.Execute();
  return stats;
}

}  // namespace haze
