// The render pipeline as a oneTBB flow graph (ARCHITECTURE.md):
//
//   [pass source] -> [limiter] -> ([light pass]) -> [gather tiles] -> [sequencer] -> [accumulate]
//                       ^------------------------------ pass done -------------------------'
//
// The source emits global pass indices until the budget is spent; the
// limiter keeps at most `max_in_flight` passes in the graph, so the light
// pass of pass k+1 overlaps the gather of pass k, never more. Accumulation
// is serial and in pass order, so the film is bitwise the same for any
// thread count. Checkpoints run inside the accumulate node and their time
// is taken off the budget clock.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <vector>

#include "engine/film/film.h"
#include "integrators/integrator.h"

namespace haze {

struct RenderBudget {
  int64_t passes = 0;      // > 0: render exactly this many passes
  double seconds = 0;      // > 0: start passes until this much render time is spent
  double cpu_seconds = 0;  // > 0: start passes until the process has used this much CPU time
                           // (core-seconds: a sharded time budget, docs/sharding.md)
};

/// Passes per film accumulation block (film.h) for a job of this budget: the
/// largest power of two <= passes / 64, within [1, 64], so a job still splits
/// into >= 64 block-aligned shards (shard_plan.h); 64 for time budgets. A
/// function of the job's budget alone, so shards and the unsplit run agree.
int64_t AccumulationBlock(const RenderBudget& budget);

struct PipelineOptions {
  RenderBudget budget;
  int64_t first_pass = 0;  // global index of the first pass (shards)
  int max_in_flight = 2;
  double checkpoint_interval = 0;  // seconds of render time between checkpoints; 0: none
  // Checkpoint schedules (ascending): a checkpoint is taken after the first
  // pass that reaches each render time / pass count. Times that pass while one
  // pass runs share one checkpoint (it records the actual time).
  std::vector<double> checkpoint_seconds;
  std::vector<int64_t> checkpoint_passes;
  const std::atomic<bool>* cancel = nullptr;  // set asynchronously (Ctrl-C): stop starting passes
};

struct PipelineStats {
  int64_t passes = 0;
  double render_seconds = 0;      // wall time, checkpoints excluded
  double cpu_seconds = 0;         // process CPU time over the same span, checkpoints excluded
  double checkpoint_seconds = 0;  // wall time spent writing checkpoints
  int checkpoints = 0;
  bool cancelled = false;
};

/// Called from the accumulate node (serially) with the film so far.
using CheckpointFn = std::function<void(const Film& film, const PipelineStats& stats)>;
/// Called after each accumulated pass (serially), e.g. for a progress bar.
using ProgressFn = std::function<void(const PipelineStats& stats)>;

/// Renders into `film` (which may already hold earlier passes).
PipelineStats RunPipeline(const Integrator& integrator, const PipelineOptions& options, Film& film,
                          const CheckpointFn& checkpoint = {}, const ProgressFn& progress = {});

/// Process CPU time in seconds (all threads).
double ProcessCpuSeconds();

}  // namespace haze
