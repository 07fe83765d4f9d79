// `haze submit MANIFEST --slurm`: an experiment as a Slurm job array, one
// task per shard (`haze run --shard $SLURM_ARRAY_TASK_ID/N`), and a merge job
// that runs after all of them succeeded (--dependency=afterok). The scripts
// are written to RESULTS/slurm/ and submitted with sbatch, or only printed
// with --dry-run. Tasks run with --resume, so a failed task is resubmitted
// alone (--tasks K), with a new merge job after it; a merge that runs with a
// shard missing refuses and writes nothing (merge.h). docs/sharding.md.
#pragma once

#include <string>
#include <vector>

namespace haze {

struct SubmitOptions {
  std::string manifest_path;
  std::string output_dir;  // "": results/<manifest name>
  int shards = 0;          // N (>= 1)
  std::string split = "auto";
  std::string only;
  std::string partition;          // "": the cluster's default
  int array_limit = 0;            // > 0: at most this many tasks at once (%M)
  std::string time_limit;         // HH:MM:SS per task, "": the partition's default
  int cpus_per_task = 0;          // > 0: --cpus-per-task, and haze --threads
  std::vector<int> tasks;         // only these array indices (resubmission); empty: all
  std::string sbatch = "sbatch";  // the sbatch command
  bool dry_run = false;
};

struct SubmitResult {
  std::string array_script, merge_script;
  std::string array_job_id, merge_job_id;  // empty for --dry-run
};

/// Throws InputError for a bad manifest, std::runtime_error naming what
/// failed (sbatch missing or refusing) otherwise.
SubmitResult SubmitSlurm(const SubmitOptions& options);

/// "0,3,5-7" -> {0, 3, 5, 6, 7}; every index in [0, shards). Throws std::invalid_argument.
std::vector<int> ParseTaskList(const std::string& text, int shards);

}  // namespace haze
