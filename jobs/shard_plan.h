// How `haze run MANIFEST --shard i/N` divides an experiment (docs/sharding.md).
//
// A job is either run whole by one shard or split into contiguous ranges of
// its global passes, one per shard. Jobs of a manifest share its budget, so
// they are the same size: with J jobs and N shards, `auto` gives the first
// floor(J/N) * N jobs whole, round robin (job j to shard j mod N), and
// splits the other J mod N across all N shards, so every shard gets the same
// work. `jobs` never splits (shard j mod N), `passes` always does.
//
// A pass budget P splits into n = min(N, ceil(P / B)) ranges of whole
// accumulation blocks of B passes (AccumulationBlock: B <= P / 64, so n can
// reach 64 or more), part k holding blocks [b k/n, b (k+1)/n). A time
// budget of T seconds splits as core-seconds: the job is given T x C
// core-seconds in all (C: the threads a shard renders with), T C / n to each
// part, which stops on its own process CPU time; part k's passes start at
// global index k * 2^32, so the parts' random streams never meet.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/graph/pipeline.h"

namespace haze {

enum class ShardSplit { kAuto, kPasses, kJobs };

struct ShardSpec {
  int index = 0;  // 0 .. count-1 (Slurm's SLURM_ARRAY_TASK_ID with --array=0-(N-1))
  int count = 1;
};

/// "i/N" with 0 <= i < N <= 100000. Throws std::invalid_argument naming the text.
ShardSpec ParseShardSpec(const std::string& text);
ShardSplit ParseShardSplit(const std::string& text);  // auto | passes | jobs
const char* ShardSplitName(ShardSplit split);

/// One shard's share of one job.
struct ShardPiece {
  size_t job = 0;
  int shard = 0;
  int part = 0, parts = 1;  // parts == 1: the whole job
  int64_t first_pass = 0;   // global index of its first pass
  RenderBudget budget;      // passes, or (split time budgets) the CPU seconds of one thread
                            // count: multiply cpu_seconds by the shard's threads
};

/// Global index stride between the parts of a split time budget.
inline constexpr int64_t kTimePartPassStride = int64_t(1) << 32;

/// Every piece of every job, in job order then part order.
std::vector<ShardPiece> PlanShards(size_t jobs, const RenderBudget& budget, int shards, ShardSplit split);

/// The file name of a piece's final film, "part-<k>-of-<n>.hzf", and of its
/// j-th checkpoint snapshot, "part-<k>-of-<n>.cp<j>.hzf".
std::string PieceFileName(const ShardPiece& piece);
std::string SnapshotFileName(const ShardPiece& piece, int checkpoint);

/// "shard-<i>-of-<N>": a shard's folder under RESULTS/shards/.
std::string ShardDirName(int index, int count);

}  // namespace haze
