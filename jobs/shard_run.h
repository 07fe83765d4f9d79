// `haze run MANIFEST --shard i/N`: shard i's pieces of the experiment
// (shard_plan.h), each rendered to a partial film (film_file.h) with a
// snapshot at every checkpoint its part of the schedule reaches, under
// RESULTS/shards/shard-<i>-of-<N>/:
//
//   shard.json                         plan identity, pieces and their status
//   jobs/<id>/part-<k>-of-<n>.hzf      final film; meta: the piece's sidecar
//   jobs/<id>/part-<k>-of-<n>.cp<j>.hzf   checkpoint snapshots
//
// Shards need no reference and measure nothing: `haze merge` does, on the
// merged films, so its results are the unsplit run's. A killed shard resumes
// with --resume, keeping its finished pieces.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "jobs/experiment.h"
#include "jobs/manifest.h"
#include "jobs/shard_plan.h"

namespace haze {

/// Runs one shard. Throws InputError for a bad manifest before anything renders.
ExperimentSummary RunShard(const ExperimentOptions& options);

/// What ties shards to one plan: the manifest, --only, N and the split.
std::string ShardPlanHash(const Manifest& manifest, const std::string& only, int count, ShardSplit split);

}  // namespace haze
