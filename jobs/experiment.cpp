#include "jobs/experiment.h"

#include <filesystem>

#include <spdlog/spdlog.h>

#include "engine/film/image_io.h"
#include "engine/util/atomic_file.h"
#include "engine/util/json_params.h"
#include "jobs/experiment_state.h"
#include "jobs/manifest.h"
#include "jobs/render_job.h"

namespace haze {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string DefaultReferenceDir() {
  auto env = [](const char* name) -> std::string {
    const char* v = std::getenv(name);
    return v ? v : "";
  };
  if (!env("HAZE_REFERENCE_DIR").empty()) return env("HAZE_REFERENCE_DIR");
  if (!env("XDG_CACHE_HOME").empty())
    return (fs::path(env("XDG_CACHE_HOME")) / "haze" / "references").string();
  if (!env("HOME").empty()) return (fs::path(env("HOME")) / ".cache" / "haze" / "references").string();
  throw std::runtime_error("no reference cache directory: set HAZE_REFERENCE_DIR (HOME is not set either)");
}

ExperimentSummary RunExperiment(const ExperimentOptions& o) {
  const Manifest m = LoadManifest(o.manifest_path);
  std::vector<ExperimentJob> jobs = ExpandManifest(m, o.only);
  if (jobs.empty()) throw InputError(m.file, "", "no job matches --only \"" + o.only + "\"");
  const std::string ref_dir = o.reference_dir.empty() ? DefaultReferenceDir() : o.reference_dir;
  const fs::path dir = o.output_dir.empty() ? fs::path("results") / m.name : fs::path(o.output_dir);
  ExperimentState state(m, std::move(jobs), dir);

  ExperimentSummary summary;
  summary.jobs = int(state.jobs().size());
  summary.results_dir = dir.string();
  if (o.dry_run) {
    state.PrintPlan(ref_dir);
    return summary;
  }

  const fs::path results_path = dir / "results.json";
  if (fs::exists(results_path) && !o.resume)
    throw std::runtime_error(
        dir.string() + " holds the results of an earlier run: pass --resume to continue it, or -o elsewhere");
  if (o.resume && fs::exists(dir)) RemoveStaleTemporaries(dir);
  fs::create_directories(dir / "jobs");
  WriteTextAtomically(dir / "manifest.json", m.json.dump(2) + "\n");
  state.BeginResults(o.resume);

  if (!state.LoadReferences(ref_dir, o.threads, o.progress, o.cancel)) {
    summary.interrupted = true;
    state.WriteResults(true);
    return summary;
  }

  // Finished jobs of an earlier run (same definition) are kept.
  const size_t n = state.jobs().size();
  for (size_t i = 0; i < n; ++i) {
    const json sidecar = ReadJsonOrNull(dir / "jobs" / state.jobs()[i].id / "image.json");
    if (o.resume && sidecar.is_object() && sidecar.value("complete", false) &&
        sidecar.value("job_hash", "") == state.JobHash(i)) {
      state.SetJob(i, "done", sidecar);
      ++summary.skipped;
    }
  }
  state.WriteResults(false);

  for (size_t i = 0; i < n; ++i) {
    if (state.JobDone(i)) continue;
    const ExperimentJob& job = state.jobs()[i];
    const fs::path job_dir = dir / "jobs" / job.id;
    fs::remove_all(job_dir);  // an unfinished job restarts from scratch
    spdlog::info("job {}/{}: {}", i + 1, n, job.id);
    RenderRequest req = JobRequest(state, i, o.threads, o.progress, o.cancel);
    req.output = (job_dir / "image.exr").string();
    req.measure = [&](const Film& film, const PipelineStats& s, bool final) {
      if (m.checkpoints.snapshots && !final) {  // the final image is image.exr
        ImageFile image;
        image.layers = film.ToImageLayers();
        WriteExr(job_dir / ("checkpoint." + std::to_string(s.passes) + ".exr"), image);
      }
      return state.Measure(i, film, s.render_seconds, s.cpu_seconds);
    };
    try {
      const RenderResult r = RunRender(req);
      if (r.stats.cancelled) {
        summary.interrupted = true;
        break;
      }
      state.SetJob(i, "done", r.sidecar);
      ++summary.done;
    } catch (const std::exception& e) {
      spdlog::error("job {} failed: {}", job.id, e.what());
      // What it wrote is no result (--resume redoes the job), and on a full disk it holds the space that
      // results.json needs.
      std::error_code ignored;
      fs::remove_all(job_dir, ignored);
      state.SetJob(i, "failed", json{{"error", e.what()}});
      ++summary.failed;
    }
    state.WriteResults(false);
  }
  state.WriteResults(true);
  return summary;
}

void RemoveStaleTemporaries(const fs::path& dir) {
  // Temporary files of writes a kill interrupted: never results, only litter.
  std::vector<fs::path> stale;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename().string().find(".tmp-") != std::string::npos)
      stale.push_back(e.path());
  for (const fs::path& p : stale) fs::remove(p);
}

RenderRequest JobRequest(const ExperimentState& state, size_t i, int threads, bool progress,
                         const std::atomic<bool>* cancel) {
  const Manifest& m = state.manifest();
  const ExperimentJob& job = state.jobs()[i];
  RenderRequest req;
  req.scene_path = job.scene->file;
  req.scene_json = &job.scene_json;
  req.scene_base_dir = job.scene_base_dir;
  req.integrator = job.method->integrator;
  req.params = job.params;
  req.budget = m.budget;
  req.charge_tables = m.charge_tables;
  req.seed = job.seed;
  req.threads = threads;
  req.order_layers = m.order_layers;
  req.checkpoint_seconds = m.checkpoints.seconds;
  req.checkpoint_passes = m.checkpoints.passes;
  req.progress = progress;
  req.cancel = cancel;
  req.sidecar_extra = {
      {"job_id", job.id}, {"job_hash", state.JobHash(i)}, {"reference_key", state.PointOf(i).ref_key}};
  return req;
}

}  // namespace haze
