// `haze run MANIFEST`: renders the references a manifest needs (cached
// across runs), then its jobs one after another, each with the whole machine,
// measuring every checkpoint against the reference off the clock. Writes
// DIR/jobs/<id>/image.{exr,json,png}, DIR/results.json and DIR/report.html
// (docs/experiments.md), all atomically; a job's sidecar, written last, says
// it finished, so --resume skips exactly the finished jobs.
#pragma once

#include <atomic>
#include <cstddef>
#include <filesystem>
#include <string>

namespace haze {

struct ExperimentOptions {
  std::string manifest_path;
  std::string output_dir;     // "": results/<manifest name>
  std::string reference_dir;  // "": DefaultReferenceDir()
  std::string only;           // glob over job ids; "": all
  bool resume = false;
  bool dry_run = false;  // print the jobs and the budget, render nothing
  int threads = 0;       // 0: all cores
  bool progress = true;
  const std::atomic<bool>* cancel = nullptr;
  // --shard i/N (shard_count > 0): render only shard i's pieces, as partial
  // films under DIR/shards/ (jobs/shard_run.h); --split chooses how.
  int shard_index = 0, shard_count = 0;
  std::string split = "auto";
};

struct ExperimentSummary {
  int jobs = 0, done = 0, skipped = 0, failed = 0;
  bool interrupted = false;
  std::string results_dir;
};

/// Throws InputError for a bad manifest before anything renders.
ExperimentSummary RunExperiment(const ExperimentOptions& options);

class ExperimentState;
struct RenderRequest;

/// The render request of job i as `haze run` makes it (budget, checkpoint
/// schedules, identity in the sidecar); the caller sets output and measure.
RenderRequest JobRequest(const ExperimentState& state, size_t job, int threads, bool progress,
                         const std::atomic<bool>* cancel);

/// Removes the temporary files of atomic writes a kill interrupted under dir.
void RemoveStaleTemporaries(const std::filesystem::path& dir);

/// $HAZE_REFERENCE_DIR, else $XDG_CACHE_HOME/haze/references, else ~/.cache/haze/references.
std::string DefaultReferenceDir();

}  // namespace haze
