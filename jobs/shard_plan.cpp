#include "jobs/shard_plan.h"

#include <charconv>
#include <stdexcept>

namespace haze {

namespace {

bool ParseInt(const std::string& s, int* out) {
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, *out);
  return !s.empty() && r.ec == std::errc() && r.ptr == end;
}

}  // namespace

ShardSpec ParseShardSpec(const std::string& text) {
  const auto slash = text.find('/');
  ShardSpec spec;
  if (slash == std::string::npos || !ParseInt(text.substr(0, slash), &spec.index) ||
      !ParseInt(text.substr(slash + 1), &spec.count) || spec.count < 1 || spec.count > 100000 ||
      spec.index < 0 || spec.index >= spec.count)
    throw std::invalid_argument("--shard expects i/N with 0 <= i < N (e.g. 0/4 ... 3/4), got \"" + text +
                                "\"");
  return spec;
}

ShardSplit ParseShardSplit(const std::string& text) {
  if (text == "auto") return ShardSplit::kAuto;
  if (text == "passes") return ShardSplit::kPasses;
  if (text == "jobs") return ShardSplit::kJobs;
  throw std::invalid_argument("--split expects auto, passes or jobs, got \"" + text + "\"");
}

const char* ShardSplitName(ShardSplit split) {
  switch (split) {
    case ShardSplit::kAuto:
      return "auto";
    case ShardSplit::kPasses:
      return "passes";
    case ShardSplit::kJobs:
      return "jobs";
  }
  return "?";
}

std::vector<ShardPiece> PlanShards(size_t jobs, const RenderBudget& budget, int shards, ShardSplit split) {
  if (shards < 1) throw std::invalid_argument("shard count must be >= 1");
  const size_t n = size_t(shards);
  const size_t whole = split == ShardSplit::kJobs ? jobs : split == ShardSplit::kPasses ? 0 : jobs / n * n;
  std::vector<ShardPiece> plan;
  for (size_t j = 0; j < jobs; ++j) {
    if (j < whole) {
      plan.push_back({j, int(j % n), 0, 1, 0, budget});
      continue;
    }
    if (budget.passes > 0) {
      // Ranges of whole accumulation blocks, so that every film but the last
      // ends where the unsplit film closes a block (film.h).
      const int64_t block = AccumulationBlock(budget);
      const int64_t blocks = (budget.passes + block - 1) / block;
      const int64_t parts = std::min<int64_t>(blocks, shards);
      for (int64_t k = 0; k < parts; ++k) {
        ShardPiece p{j, int(k), int(k), int(parts), blocks * k / parts * block, {}};
        p.budget.passes = std::min(budget.passes, blocks * (k + 1) / parts * block) - p.first_pass;
        plan.push_back(p);
      }
    } else {
      for (int k = 0; k < shards; ++k) {
        ShardPiece p{j, k, k, shards, kTimePartPassStride * k, {}};
        p.budget.cpu_seconds = budget.seconds / double(shards);  // per thread of the shard
        plan.push_back(p);
      }
    }
  }
  return plan;
}

std::string PieceFileName(const ShardPiece& p) {
  return "part-" + std::to_string(p.part) + "-of-" + std::to_string(p.parts) + ".hzf";
}

std::string SnapshotFileName(const ShardPiece& p, int checkpoint) {
  return "part-" + std::to_string(p.part) + "-of-" + std::to_string(p.parts) + ".cp" +
         std::to_string(checkpoint) + ".hzf";
}

std::string ShardDirName(int index, int count) {
  return "shard-" + std::to_string(index) + "-of-" + std::to_string(count);
}

}  // namespace haze
