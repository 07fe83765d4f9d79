// `haze merge DIR...`: shards (shard_run.h) into what the unsplit `haze run`
// writes — DIR/jobs/<id>/image.{exr,json,png}, results.json, report.html.
//
// Every shard of the plan must be there exactly once, finished, and made
// from the manifest as it is now; otherwise nothing is written and the error
// names the missing, duplicate, unfinished or stale shards. Films are exact
// (film.h), so at fixed pass counts the merged images are bitwise those of
// the unsplit run, and so are the metrics of pass checkpoints. Times are
// sums over the parts (the time one machine like theirs would have taken);
// a split time budget is accounted as core-seconds (shard_plan.h) and the
// job's sidecar and the report say so. Merging again gives the same files.
#pragma once

#include <atomic>
#include <string>
#include <vector>

#include "jobs/experiment.h"

namespace haze {

struct MergeOptions {
  std::vector<std::string> dirs;  // results dirs (with shards/) or shard dirs
  std::string output_dir;         // "": the results dir the shards were run for
  std::string reference_dir;      // "": DefaultReferenceDir()
  int threads = 0;                // for references that are not cached yet
  bool progress = true;
  const std::atomic<bool>* cancel = nullptr;
};

/// Throws std::runtime_error (InputError for a bad manifest) before writing anything.
ExperimentSummary RunMerge(const MergeOptions& options);

}  // namespace haze
