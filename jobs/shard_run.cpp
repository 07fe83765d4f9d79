#include "jobs/shard_run.h"

#include <cstdio>
#include <filesystem>

#include <spdlog/spdlog.h>
#include <tbb/info.h>

#include "engine/film/film_file.h"
#include "engine/util/atomic_file.h"
#include "engine/util/hash.h"
#include "engine/util/json_params.h"
#include "jobs/experiment_state.h"
#include "jobs/render_job.h"

namespace haze {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string ShardPlanHash(const Manifest& m, const std::string& only, int count, ShardSplit split) {
  const std::string s =
      json{{"manifest", m.json}, {"only", only}, {"count", count}, {"split", ShardSplitName(split)}}.dump();
  return Hex64(Xxh64(s));
}

namespace {

json BudgetJson(const RenderBudget& b) {
  return {{"passes", b.passes}, {"seconds", b.seconds}, {"cpu_seconds", b.cpu_seconds}};
}

// The checkpoint schedule of a piece, in its own pass count and time: global
// pass counts inside its range (pass budgets), and each time of the schedule
// divided among the parts, which render side by side.
void LocalSchedule(const Manifest& m, const ShardPiece& piece, RenderRequest& req) {
  req.checkpoint_passes.clear();
  if (piece.budget.passes > 0)
    for (int64_t k : m.checkpoints.passes)
      if (k > piece.first_pass && k <= piece.first_pass + piece.budget.passes)
        req.checkpoint_passes.push_back(k - piece.first_pass);
  req.checkpoint_seconds.clear();
  for (double t : m.checkpoints.seconds) req.checkpoint_seconds.push_back(t / piece.parts);
}

// A finished piece of an earlier run of this shard, rendered for the same job definition.
bool PieceDone(const fs::path& file, const std::string& job_hash, const ShardPiece& piece) {
  if (!fs::exists(file)) return false;
  try {
    const json meta = ReadFilmFileMeta(file);
    return meta.value("complete", false) && meta.value("job_hash", "") == job_hash &&
           meta.value("first_pass", int64_t(-1)) == piece.first_pass;
  } catch (const std::exception&) {
    return false;  // damaged: render it again
  }
}

void RemovePieceFiles(const fs::path& job_dir, const ShardPiece& piece) {
  if (!fs::exists(job_dir)) return;
  const std::string stem = "part-" + std::to_string(piece.part) + "-of-" + std::to_string(piece.parts) + ".";
  std::vector<fs::path> old;
  for (const auto& e : fs::directory_iterator(job_dir))
    if (e.path().filename().string().rfind(stem, 0) == 0) old.push_back(e.path());
  for (const fs::path& p : old) fs::remove(p);
}

}  // namespace

ExperimentSummary RunShard(const ExperimentOptions& o) {
  const Manifest m = LoadManifest(o.manifest_path);
  std::vector<ExperimentJob> jobs = ExpandManifest(m, o.only);
  if (jobs.empty()) throw InputError(m.file, "", "no job matches --only \"" + o.only + "\"");
  const ShardSplit split = ParseShardSplit(o.split);
  const fs::path dir =
      fs::absolute(o.output_dir.empty() ? fs::path("results") / m.name : fs::path(o.output_dir));
  const fs::path shard_dir = dir / "shards" / ShardDirName(o.shard_index, o.shard_count);
  ExperimentState state(m, std::move(jobs), dir);
  const std::vector<ShardPiece> plan = PlanShards(state.jobs().size(), m.budget, o.shard_count, split);
  std::vector<ShardPiece> mine;
  for (const ShardPiece& p : plan)
    if (p.shard == o.shard_index) mine.push_back(p);
  const int threads = o.threads > 0 ? o.threads : tbb::info::default_concurrency();

  ExperimentSummary summary;
  summary.jobs = int(mine.size());
  summary.results_dir = shard_dir.string();
  if (o.dry_run) {
    std::printf("shard %d of %d (split %s): %zu pieces -> %s\n", o.shard_index, o.shard_count,
                ShardSplitName(split), mine.size(), shard_dir.string().c_str());
    for (const ShardPiece& p : mine)
      std::printf("  %-48s part %d/%d, first pass %lld, %s\n", state.jobs()[p.job].id.c_str(), p.part + 1,
                  p.parts, static_cast<long long>(p.first_pass),
                  p.budget.passes > 0    ? (std::to_string(p.budget.passes) + " passes").c_str()
                  : p.budget.seconds > 0 ? (json(p.budget.seconds).dump() + " s").c_str()
                                         : (json(p.budget.cpu_seconds * threads).dump() + " core-s").c_str());
    return summary;
  }

  const fs::path shard_json = shard_dir / "shard.json";
  if (fs::exists(shard_json) && !o.resume)
    throw std::runtime_error(
        shard_dir.string() +
        " holds an earlier run of this shard: pass --resume to continue it, or -o elsewhere");
  if (o.resume && fs::exists(shard_dir)) RemoveStaleTemporaries(shard_dir);
  fs::create_directories(shard_dir);

  json record = {{"format", "haze-shard-1"},
                 {"manifest_file", fs::absolute(m.file).string()},
                 {"manifest_name", m.name},
                 {"only", o.only},
                 {"split", ShardSplitName(split)},
                 {"index", o.shard_index},
                 {"count", o.shard_count},
                 {"plan_hash", ShardPlanHash(m, o.only, o.shard_count, split)},
                 {"results_dir", dir.string()},
                 {"threads", threads},
                 {"machine", MachineJson()},
                 {"started_at", UtcNow()},
                 {"complete", false}};
  std::vector<json> pieces;
  for (const ShardPiece& p : mine)
    pieces.push_back({{"job", state.jobs()[p.job].id},
                      {"job_hash", state.JobHash(p.job)},
                      {"part", p.part},
                      {"parts", p.parts},
                      {"first_pass", p.first_pass},
                      {"budget", BudgetJson(p.budget)},
                      {"file", "jobs/" + state.jobs()[p.job].id + "/" + PieceFileName(p)},
                      {"status", "pending"}});
  auto write_record = [&] {
    record["pieces"] = pieces;
    record["updated_at"] = UtcNow();
    bool all = true;
    for (const json& p : pieces) all &= p["status"] == "done";
    record["complete"] = all;
    WriteTextAtomically(shard_json, record.dump(2) + "\n");
  };
  write_record();

  for (size_t n = 0; n < mine.size(); ++n) {
    const ShardPiece& piece = mine[n];
    const ExperimentJob& job = state.jobs()[piece.job];
    const fs::path job_dir = shard_dir / "jobs" / job.id;
    const fs::path film_path = job_dir / PieceFileName(piece);
    if (o.resume && PieceDone(film_path, state.JobHash(piece.job), piece)) {
      pieces[n]["status"] = "done";
      ++summary.skipped;
      continue;
    }
    RemovePieceFiles(job_dir, piece);  // an unfinished piece restarts from scratch
    spdlog::info("shard {}/{}: piece {}/{}: {} part {}/{}", o.shard_index, o.shard_count, n + 1, mine.size(),
                 job.id, piece.part + 1, piece.parts);
    RenderRequest req = JobRequest(state, piece.job, threads, o.progress, o.cancel);
    req.first_pass = piece.first_pass;
    req.budget = piece.budget;
    req.budget.cpu_seconds *= threads;                     // core-seconds of this shard's threads
    req.accumulation_block = AccumulationBlock(m.budget);  // the whole job's blocks
    LocalSchedule(m, piece, req);
    req.output = (job_dir / "unused.exr").string();  // only its folder: the film goes to film_output
    req.film_output = film_path.string();
    req.sidecar_extra["shard"] = {{"index", o.shard_index},
                                  {"count", o.shard_count},
                                  {"part", piece.part},
                                  {"parts", piece.parts},
                                  {"split", ShardSplitName(split)}};
    int snapshot = 0;
    req.measure = [&](const Film& film, const PipelineStats& s, bool final) {
      json cp = {{"seconds", s.render_seconds}, {"cpu_seconds", s.cpu_seconds}, {"passes", s.passes}};
      if (!final) {
        const std::string name = SnapshotFileName(piece, snapshot++);
        WriteFilmFile(job_dir / name, film, cp);
        cp["file"] = name;
      }
      return cp;
    };
    try {
      const RenderResult r = RunRender(req);
      if (r.stats.cancelled) {
        summary.interrupted = true;
        break;
      }
      pieces[n]["status"] = "done";
      pieces[n]["passes"] = r.stats.passes;
      ++summary.done;
    } catch (const std::exception& e) {
      spdlog::error("piece {} part {}/{} failed: {}", job.id, piece.part + 1, piece.parts, e.what());
      pieces[n]["status"] = "failed";
      pieces[n]["error"] = e.what();
      ++summary.failed;
    }
    write_record();
  }
  write_record();
  return summary;
}

}  // namespace haze
