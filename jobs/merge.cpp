#include "jobs/merge.h"

#include <algorithm>
#include <filesystem>
#include <optional>

#include <spdlog/spdlog.h>

#include "engine/film/film_file.h"
#include "engine/util/atomic_file.h"
#include "engine/util/json_params.h"
#include "jobs/experiment_state.h"
#include "jobs/render_job.h"
#include "jobs/shard_plan.h"
#include "jobs/shard_run.h"

namespace haze {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

struct ShardDir {
  fs::path path;
  json record;
};

ShardDir ReadShard(const fs::path& dir) {
  const json record = ReadJsonOrNull(dir / "shard.json");
  if (!record.is_object() || record.value("format", "") != "haze-shard-1" || !record.contains("index") ||
      !record.contains("count") || !record.contains("plan_hash"))
    throw std::runtime_error((dir / "shard.json").string() + ": not a readable shard record");
  return {dir, record};
}

// Each argument is a shard folder (with shard.json) or a results folder whose
// shards/ holds them.
std::vector<ShardDir> FindShards(const std::vector<std::string>& dirs) {
  std::vector<ShardDir> out;
  for (const std::string& d : dirs) {
    const fs::path dir(d);
    if (fs::exists(dir / "shard.json")) {
      out.push_back(ReadShard(dir));
    } else if (fs::is_directory(dir / "shards")) {
      std::vector<fs::path> subs;
      for (const auto& e : fs::directory_iterator(dir / "shards"))
        if (fs::exists(e.path() / "shard.json")) subs.push_back(e.path());
      std::sort(subs.begin(), subs.end());
      if (subs.empty()) throw std::runtime_error((dir / "shards").string() + " holds no shard");
      for (const fs::path& s : subs) out.push_back(ReadShard(s));
    } else {
      throw std::runtime_error(d + ": neither a shard folder (shard.json) nor a results folder with shards/");
    }
  }
  if (out.empty()) throw std::runtime_error("no shard folder given");
  return out;
}

std::string IndexList(const std::vector<int>& v) {
  std::string s;
  for (int i : v) s += (s.empty() ? "" : ", ") + std::to_string(i);
  return s;
}

// One shard per index, all of one plan and all finished; else an error naming them.
std::vector<const ShardDir*> CheckShards(const std::vector<ShardDir>& shards) {
  const json& first = shards[0].record;
  const int count = first["count"].get<int>();
  std::vector<const ShardDir*> by_index(size_t(count), nullptr);
  for (const ShardDir& s : shards) {
    if (s.record["plan_hash"] != first["plan_hash"] || s.record["count"] != first["count"])
      throw std::runtime_error(shards[0].path.string() + " and " + s.path.string() +
                               " are shards of different plans (the manifest, --only, N or --split differ)");
    const int i = s.record["index"].get<int>();
    if (i < 0 || i >= count) throw std::runtime_error(s.path.string() + ": shard index out of range");
    const ShardDir*& slot = by_index[size_t(i)];
    if (slot && !fs::equivalent(slot->path, s.path))
      throw std::runtime_error("shard " + std::to_string(i) + " of " + std::to_string(count) +
                               " is there twice: " + slot->path.string() + " and " + s.path.string());
    slot = &s;
  }
  std::vector<int> missing, unfinished;
  for (int i = 0; i < count; ++i) {
    if (!by_index[size_t(i)])
      missing.push_back(i);
    else if (!by_index[size_t(i)]->record.value("complete", false))
      unfinished.push_back(i);
  }
  const std::string manifest = first.value("manifest_file", "MANIFEST");
  if (!missing.empty())
    throw std::runtime_error("missing shard" + std::string(missing.size() > 1 ? "s " : " ") +
                             IndexList(missing) + " of " + std::to_string(count) + ": run `haze run " +
                             manifest + " --shard " + std::to_string(missing[0]) + "/" +
                             std::to_string(count) + "` (and the others)");
  if (!unfinished.empty()) {
    std::string where;
    for (int i : unfinished) where += (where.empty() ? "" : ", ") + by_index[size_t(i)]->path.string();
    throw std::runtime_error("unfinished shard" + std::string(unfinished.size() > 1 ? "s " : " ") +
                             IndexList(unfinished) + " of " + std::to_string(count) + " (" + where +
                             "): run them again with --resume");
  }
  return by_index;
}

struct Piece {
  ShardPiece plan;
  fs::path job_dir;  // in its shard
  json meta;         // the piece's sidecar
  fs::path Final() const { return job_dir / PieceFileName(plan); }
};

Film ReadFilm(const fs::path& path) { return ReadFilmFile(path).film; }

void Accumulate(std::optional<Film>& into, const Film& film) {
  if (into)
    into->Merge(film);
  else
    into = film;
}

// The checkpoints of the merged job: each pass count of the schedule from the
// parts' films and snapshots (bitwise the unsplit job's film there), and each
// time of the schedule from every part's snapshot at its share of it.
json MergedCheckpoints(const ExperimentState& state, size_t job, const std::vector<Piece>& pieces) {
  const Manifest& m = state.manifest();
  json out = json::array();
  auto snapshot_where = [](const Piece& p, auto&& pred) -> const json* {
    const auto list = p.meta.find("checkpoints");
    if (list == p.meta.end() || !list->is_array()) return nullptr;
    for (const json& cp : *list)
      if (cp.contains("file") && pred(cp)) return &cp;
    return nullptr;
  };
  if (m.budget.passes > 0) {
    // Ascending k: the pieces that end by k join a running prefix, read once.
    std::vector<int64_t> ks = m.checkpoints.passes;
    std::sort(ks.begin(), ks.end());
    std::optional<Film> prefix;
    double prefix_seconds = 0, prefix_cpu = 0;
    size_t done = 0;  // pieces in the prefix
    for (int64_t k : ks) {
      if (k <= 0 || k > m.budget.passes) continue;
      for (; done < pieces.size() && pieces[done].plan.first_pass + pieces[done].plan.budget.passes <= k;
           ++done) {
        Accumulate(prefix, ReadFilm(pieces[done].Final()));
        prefix_seconds += pieces[done].meta.value("wall_seconds", 0.0);
        prefix_cpu += pieces[done].meta.value("cpu_seconds", 0.0);
      }
      std::optional<Film> film = prefix;
      double seconds = prefix_seconds, cpu = prefix_cpu;
      if (done < pieces.size() && pieces[done].plan.first_pass < k) {  // k falls inside this piece
        const Piece& p = pieces[done];
        const int64_t local = k - p.plan.first_pass;
        const json* cp =
            snapshot_where(p, [&](const json& c) { return c.value("passes", int64_t(0)) == local; });
        if (!cp) throw std::runtime_error(p.Final().string() + ": no snapshot at pass " + std::to_string(k));
        Accumulate(film, ReadFilm(p.job_dir / cp->at("file").get<std::string>()));
        seconds += cp->value("seconds", 0.0);
        cpu += cp->value("cpu_seconds", 0.0);
      }
      if (film) out.push_back(state.Measure(job, *film, seconds, cpu));
    }
  }
  for (double t : m.checkpoints.seconds) {
    std::optional<Film> film;
    double seconds = 0, cpu = 0;
    bool reached = false;  // by some part still running: otherwise the job ended before t
    for (const Piece& p : pieces) {
      const double local = t / p.plan.parts;
      const json* cp = snapshot_where(p, [&](const json& c) { return c.value("seconds", 0.0) >= local; });
      if (cp) {
        reached = true;
        Accumulate(film, ReadFilm(p.job_dir / cp->at("file").get<std::string>()));
        seconds += cp->value("seconds", 0.0);
        cpu += cp->value("cpu_seconds", 0.0);
      } else {
        Accumulate(film, ReadFilm(p.Final()));
        seconds += p.meta.value("wall_seconds", 0.0);
        cpu += p.meta.value("cpu_seconds", 0.0);
      }
    }
    if (reached && film) out.push_back(state.Measure(job, *film, seconds, cpu));
  }
  std::vector<json> sorted(out.begin(), out.end());
  std::stable_sort(sorted.begin(), sorted.end(), [](const json& a, const json& b) {
    return a.value("seconds", 0.0) < b.value("seconds", 0.0);
  });
  return sorted;
}

}  // namespace

ExperimentSummary RunMerge(const MergeOptions& o) {
  const std::vector<ShardDir> shards = FindShards(o.dirs);
  const std::vector<const ShardDir*> by_index = CheckShards(shards);
  const json& first = shards[0].record;
  const int count = first["count"].get<int>();
  const Manifest m = LoadManifest(first.value("manifest_file", ""));
  const std::string only = first.value("only", "");
  const ShardSplit split = ParseShardSplit(first.value("split", "auto"));
  if (ShardPlanHash(m, only, count, split) != first["plan_hash"].get<std::string>())
    throw std::runtime_error(m.file + " changed since the shards ran (plan " +
                             first["plan_hash"].get<std::string>() +
                             "): run them again, or restore the manifest");
  std::vector<ExperimentJob> jobs = ExpandManifest(m, only);
  const fs::path dir =
      o.output_dir.empty() ? fs::path(first.value("results_dir", "")) : fs::path(o.output_dir);
  ExperimentState state(m, std::move(jobs), dir);
  const std::vector<ShardPiece> plan = PlanShards(state.jobs().size(), m.budget, count, split);

  // Every piece file is there and made for the job as it is now, before anything is written.
  std::vector<std::vector<Piece>> pieces(state.jobs().size());
  for (const ShardPiece& sp : plan) {
    const ExperimentJob& job = state.jobs()[sp.job];
    Piece p{sp, by_index[size_t(sp.shard)]->path / "jobs" / job.id, {}};
    if (!fs::exists(p.Final()))
      throw std::runtime_error("shard " + std::to_string(sp.shard) + ": " + p.Final().string() +
                               " is missing");
    p.meta = ReadFilmFileMeta(p.Final());
    if (!p.meta.value("complete", false) || p.meta.value("job_hash", "") != state.JobHash(sp.job) ||
        p.meta.value("first_pass", int64_t(-1)) != sp.first_pass)
      throw std::runtime_error(
          p.Final().string() +
          ": not a finished piece of this job as the manifest defines it now (rerun the shard)");
    pieces[sp.job].push_back(std::move(p));
  }

  ExperimentSummary summary;
  summary.jobs = int(state.jobs().size());
  summary.results_dir = dir.string();
  fs::create_directories(dir / "jobs");
  WriteTextAtomically(dir / "manifest.json", m.json.dump(2) + "\n");
  state.BeginResults(true);
  if (!state.LoadReferences(o.reference_dir.empty() ? DefaultReferenceDir() : o.reference_dir, o.threads,
                            o.progress, o.cancel)) {
    summary.interrupted = true;
    return summary;
  }

  int split_jobs = 0;
  double core_seconds_budget = 0, core_seconds_spent = 0;
  for (size_t i = 0; i < state.jobs().size(); ++i) {
    const ExperimentJob& job = state.jobs()[i];
    const std::vector<Piece>& parts = pieces[i];
    spdlog::info("merge {}/{}: {} ({} part{})", i + 1, state.jobs().size(), job.id, parts.size(),
                 parts.size() > 1 ? "s" : "");
    std::optional<Film> film;
    double wall = 0, cpu = 0, checkpoint = 0, tables = 0, budget_cpu = 0;
    int64_t built = 0, loaded = 0;
    json shard_records = json::array(), table_list = json::array(), gain_list = json::array();
    for (const Piece& p : parts) {
      Accumulate(film, ReadFilm(p.Final()));
      wall += p.meta.value("wall_seconds", 0.0);
      cpu += p.meta.value("cpu_seconds", 0.0);
      checkpoint += p.meta.value("checkpoint_seconds", 0.0);
      tables += p.meta.value("table_seconds", 0.0);
      budget_cpu += p.meta["budget"].value("cpu_seconds", 0.0);
      if (p.meta.contains("tables")) {
        built += p.meta["tables"].value("built", 0);
        loaded += p.meta["tables"].value("from_cache", 0);
        // Every part ran its own tables stage: its rows, in part order.
        for (const json& row : p.meta["tables"].value("list", json::array())) table_list.push_back(row);
        for (const json& row : p.meta["tables"].value("gains", json::array())) gain_list.push_back(row);
      }
      shard_records.push_back(
          {{"shard", p.plan.shard},
           {"part", p.plan.part},
           {"parts", p.plan.parts},
           {"first_pass", p.plan.first_pass},
           {"passes", p.meta.value("passes", 0)},
           {"wall_seconds", p.meta.value("wall_seconds", 0.0)},
           {"cpu_seconds", p.meta.value("cpu_seconds", 0.0)},
           {"table_seconds", p.meta.value("table_seconds", 0.0)},
           {"threads", p.meta.value("threads", 0)},
           {"host", by_index[size_t(p.plan.shard)]->record["machine"].value("hostname", "")}});
    }
    // The unsplit job's sidecar, from the first part's, with the sums of all.
    json sidecar = parts[0].meta;
    for (const char* k : {"shard", "render_budget_cpu_seconds", "checkpoints", "final"}) sidecar.erase(k);
    sidecar["first_pass"] = 0;
    sidecar["passes"] = film->passes();
    sidecar["spp"] = film->passes();
    sidecar["budget"] = {
        {"passes", m.budget.passes}, {"seconds", m.budget.seconds}, {"charge_tables", m.charge_tables}};
    sidecar["wall_seconds"] = wall;
    sidecar["cpu_seconds"] = cpu;
    sidecar["checkpoint_seconds"] = checkpoint;
    sidecar["table_seconds"] = tables;
    if (parts[0].meta.contains("tables"))
      sidecar["tables"] = {
          {"built", built}, {"from_cache", loaded}, {"list", table_list}, {"gains", gain_list}};
    sidecar["discarded_samples"] = film->discarded();
    sidecar["interrupted"] = false;
    sidecar["complete"] = true;
    sidecar["written_at"] = UtcNow();
    sidecar["shards"] = shard_records;
    if (budget_cpu > 0) {  // a split time budget: core-seconds
      ++split_jobs;
      core_seconds_budget += budget_cpu;
      core_seconds_spent += cpu;
      sidecar["budget_accounting"] = {
          {"mode", "core-seconds"},
          {"budget_core_seconds", budget_cpu},
          {"spent_cpu_seconds", cpu},
          {"note", "the time budget times the threads of each shard, divided among the " +
                       std::to_string(parts.size()) + " parts; each part stopped on its own CPU time"}};
    } else if (parts.size() > 1) {
      ++split_jobs;
    }
    sidecar["checkpoints"] = MergedCheckpoints(state, i, parts);
    sidecar["final"] = state.Measure(i, *film, wall, cpu);
    WriteRenderOutputs((dir / "jobs" / job.id / "image.exr").string(), *film, sidecar);
    state.SetJob(i, "done", sidecar);
    ++summary.done;
    state.WriteResults(false);
  }

  std::string text = std::to_string(count) + " shard" + (count > 1 ? "s" : "") + " (split " +
                     ShardSplitName(split) +
                     "): " + std::to_string(state.jobs().size() - size_t(split_jobs)) + " jobs whole, " +
                     std::to_string(split_jobs) + " split into pass ranges";
  if (core_seconds_budget > 0)
    text +=
        "; split time budgets as core-seconds (budget x each shard's threads, divided among the parts): " +
        json(core_seconds_budget).dump() + " core-s budgeted, " + json(core_seconds_spent).dump() + " spent";
  text += "; times are sums over the parts";
  json dirs = json::array();
  for (const ShardDir* s : by_index) dirs.push_back(fs::absolute(s->path).string());
  state.Annotate("sharding", {{"count", count},
                              {"split", ShardSplitName(split)},
                              {"plan_hash", first["plan_hash"]},
                              {"split_jobs", split_jobs},
                              {"core_seconds_budget", core_seconds_budget},
                              {"core_seconds_spent", core_seconds_spent},
                              {"shard_dirs", dirs},
                              {"merged_at", UtcNow()},
                              {"summary", text}});
  state.WriteResults(true);
  return summary;
}

}  // namespace haze
