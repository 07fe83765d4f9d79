// haze command line: render, run, merge, submit, report, compare, list, validate, diff, tables.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "engine/film/image_io.h"
#include "engine/scene/scene.h"
#include "engine/util/json_params.h"
#include "engine/util/version.h"
#include "integrators/registry.h"
#include "jobs/compare.h"
#include "jobs/experiment.h"
#include "jobs/manifest.h"
#include "jobs/merge.h"
#include "jobs/metrics.h"
#include "jobs/render_job.h"
#include "jobs/report.h"
#include "jobs/shard_plan.h"
#include "jobs/shard_run.h"
#include "jobs/slurm_submit.h"
#include "jobs/tables_command.h"

namespace {

// Set by SIGINT/SIGTERM; the pipeline stops starting passes and the job
// writes the complete passes. The only process-wide state, and it is the
// CLI's: library code receives a pointer to it.
std::atomic<bool> g_interrupted{false};

extern "C" void OnSignal(int) {
  if (g_interrupted.exchange(true)) std::_Exit(130);  // second Ctrl-C: leave now
}

std::map<std::string, std::string> ParseSets(const std::vector<std::string>& sets) {
  std::map<std::string, std::string> out;
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw std::invalid_argument("--set expects key=value, got \"" + s + "\"");
    out[s.substr(0, eq)] = s.substr(eq + 1);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"haze: batch renderer for participating media"};
  app.set_version_flag("--version", haze::kVersion);
  app.require_subcommand(1);
  app.fallthrough();  // -v and -q also work after the subcommand
  int verbosity = 0;
  bool quiet = false;
  app.add_flag("-v,--verbose", verbosity, "more log output (repeat for trace)");
  app.add_flag("-q,--quiet", quiet, "only warnings and errors, no progress bar");

  // render
  haze::RenderRequest req;
  std::vector<std::string> sets;
  int64_t spp = 0;
  double seconds = 0;
  auto* render = app.add_subcommand("render", "render a scene with one integrator");
  render->add_option("scene", req.scene_path, "scene JSON file")->required()->check(CLI::ExistingFile);
  render->add_option("--integrator,-i", req.integrator, "job type (see `haze list`)")->capture_default_str();
  render->add_option("--set", sets, "integrator parameter key=value (repeatable)");
  auto* spp_opt = render->add_option("--spp", spp, "samples per pixel (= passes)")
                      ->check(CLI::Range(int64_t(1), int64_t(1000000000)));
  auto* time_opt =
      render->add_option("--time", seconds, "render time budget in seconds")->check(CLI::Range(1e-6, 1e6));
  spp_opt->excludes(time_opt);
  render->add_option("--seed", req.seed, "random seed")->capture_default_str();
  render->add_option("--threads,-t", req.threads, "worker threads (0: all cores)")->capture_default_str();
  render->add_option("--first-pass", req.first_pass, "global index of the first pass (shards)")
      ->capture_default_str();
  render->add_option("--order-layers", req.order_layers, "N: layers order.0..order.N-1 and order.Nplus")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  render->add_option("--checkpoint", req.checkpoint_interval, "seconds between checkpoints (0: none)")
      ->capture_default_str();
  render->add_option("--exposure", req.png_exposure, "PNG preview exposure in stops")->capture_default_str();
  render->add_option("-o,--output", req.output, "output EXR path (OUT.json, OUT.png beside it)")->required();

  // run
  haze::ExperimentOptions exp;
  auto* run =
      app.add_subcommand("run", "run an experiment manifest: references, jobs, results.json, report.html");
  run->add_option("manifest", exp.manifest_path, "manifest JSON file")->required()->check(CLI::ExistingFile);
  run->add_option("-o,--output", exp.output_dir, "results directory (default: results/<manifest name>)");
  run->add_flag("--resume", exp.resume, "continue an earlier run: keep finished jobs, redo the rest");
  run->add_option("--only", exp.only, "only the jobs whose id matches this glob, e.g. 'sphere.*.s1'");
  run->add_flag("--dry-run", exp.dry_run, "print the jobs and the total budget, render nothing");
  run->add_option("--threads,-t", exp.threads, "worker threads (0: all cores)")->capture_default_str();
  run->add_option("--reference-dir", exp.reference_dir,
                  "reference cache (default: $HAZE_REFERENCE_DIR, else ~/.cache/haze/references)");
  std::string shard_text;
  run->add_option("--shard", shard_text,
                  "render only shard i of N (0 <= i < N) as partial films under DIR/shards/; combine with "
                  "`haze merge DIR`");
  run->add_option("--split", exp.split, "how shards divide the jobs: auto, passes (split every job) or jobs")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "passes", "jobs"}));

  haze::MergeOptions merge_opts;
  auto* merge = app.add_subcommand(
      "merge",
      "merge the shards of a run (results dirs or shard dirs) into its jobs, results.json and report");
  merge->add_option("dirs", merge_opts.dirs, "results directories holding shards/, or shard directories")
      ->required()
      ->check(CLI::ExistingDirectory);
  merge->add_option("-o,--output", merge_opts.output_dir,
                    "results directory to write (default: the one the shards were run for)");
  merge->add_option("--reference-dir", merge_opts.reference_dir,
                    "reference cache (default: $HAZE_REFERENCE_DIR, else ~/.cache/haze/references)");
  merge->add_option("--threads,-t", merge_opts.threads, "worker threads for references still to render")
      ->capture_default_str();

  haze::SubmitOptions submit_opts;
  bool slurm = false;
  std::string task_list;
  auto* submit = app.add_subcommand("submit", "submit a manifest to a cluster as shards plus a merge job");
  submit->add_option("manifest", submit_opts.manifest_path, "manifest JSON file")
      ->required()
      ->check(CLI::ExistingFile);
  submit
      ->add_flag("--slurm", slurm, "as a Slurm job array and an afterok merge job (the one engine supported)")
      ->required();
  submit->add_option("--shards,-n", submit_opts.shards, "number of shards N (array tasks)")
      ->required()
      ->check(CLI::Range(1, 100000));
  submit->add_option("--split", submit_opts.split, "how shards divide the jobs: auto, passes or jobs")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "passes", "jobs"}));
  submit->add_option("--only", submit_opts.only, "only the jobs whose id matches this glob");
  submit->add_option("-o,--output", submit_opts.output_dir,
                     "results directory (default: results/<manifest name>)");
  submit->add_option("--partition", submit_opts.partition, "Slurm partition (default: the cluster's)");
  submit->add_option("--array-limit", submit_opts.array_limit, "at most this many tasks at once")
      ->check(CLI::Range(1, 100000));
  submit->add_option("--time", submit_opts.time_limit, "time limit per task, HH:MM:SS");
  submit->add_option("--cpus-per-task", submit_opts.cpus_per_task, "CPUs per task (haze uses them all)")
      ->check(CLI::Range(1, 4096));
  submit->add_option("--tasks", task_list, "only these shards, e.g. 3 or 0,4-6 (resubmit failed tasks)");
  submit->add_option("--sbatch", submit_opts.sbatch, "sbatch command")->capture_default_str();
  submit->add_flag("--dry-run", submit_opts.dry_run,
                   "print the scripts and the sbatch commands, submit nothing");

  std::string report_dir;
  auto* report = app.add_subcommand("report", "rewrite DIR/report.html from DIR/results.json");
  report->add_option("dir", report_dir, "results directory")->required()->check(CLI::ExistingDirectory);

  haze::CompareOptions cmp;
  auto* compare =
      app.add_subcommand("compare", "compare two results directories; exit 1 when a metric regressed");
  compare->add_option("old", cmp.old_dir, "results directory of the earlier run")->required();
  compare->add_option("new", cmp.new_dir, "results directory of the new run")->required();
  compare->add_option("--metric", cmp.metrics, "final metric to compare (repeatable)")->capture_default_str();
  compare->add_option("--layer", cmp.layer, "layer whose metrics are compared")->capture_default_str();
  compare->add_option("--tolerance", cmp.tolerance, "allowed relative increase")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);

  auto* list = app.add_subcommand("list", "list job types and their parameters");

  std::string validate_path;
  auto* validate = app.add_subcommand("validate", "check a scene or manifest file without rendering");
  validate->add_option("file", validate_path, "scene or manifest JSON file")->required();

  std::string diff_a, diff_b, diff_layer = "color";
  auto* diff = app.add_subcommand("diff", "compare an image against a reference: MSE, relMSE, means");
  diff->add_option("image", diff_a, "EXR to test")->required()->check(CLI::ExistingFile);
  diff->add_option("reference", diff_b, "reference EXR")->required()->check(CLI::ExistingFile);
  diff->add_option("--layer", diff_layer, "layer to compare")->capture_default_str();

  haze::TablesArgs tables;
  haze::AddTablesCommand(app, tables);

  CLI11_PARSE(app, argc, argv);
  spdlog::set_pattern("[%H:%M:%S] [%^%l%$] %v");
  spdlog::set_level(quiet ? spdlog::level::warn
                          : (verbosity >= 2 ? spdlog::level::trace
                                            : (verbosity == 1 ? spdlog::level::debug : spdlog::level::info)));

  if (*tables.group) return haze::RunTablesCommand(tables, quiet);
  try {
    if (*render) {
      if (spp == 0 && seconds == 0) throw std::invalid_argument("give a budget: --spp N or --time SEC");
      req.budget.passes = spp;
      req.budget.seconds = seconds;
      req.params = ParseSets(sets);
      req.progress = !quiet;
      req.cancel = &g_interrupted;
      std::signal(SIGINT, OnSignal);
      std::signal(SIGTERM, OnSignal);
      const auto result = haze::RunRender(req);
      std::printf("wrote %s %s %s (%lld passes, %.2f s)\n", result.exr_path.c_str(), result.json_path.c_str(),
                  result.png_path.c_str(), static_cast<long long>(result.stats.passes),
                  result.stats.render_seconds);
      return result.stats.cancelled ? 130 : 0;
    }
    if (*list) {
      std::cout << haze::DescribeIntegrators();
      return 0;
    }
    if (*run) {
      exp.progress = !quiet;
      exp.cancel = &g_interrupted;
      std::signal(SIGINT, OnSignal);
      std::signal(SIGTERM, OnSignal);
      if (!shard_text.empty()) {
        const haze::ShardSpec spec = haze::ParseShardSpec(shard_text);
        exp.shard_index = spec.index;
        exp.shard_count = spec.count;
        const auto summary = haze::RunShard(exp);
        if (exp.dry_run) return 0;
        std::printf("shard %d of %d: %d pieces: %d rendered, %d kept from before, %d failed%s\nshard: %s\n",
                    spec.index, spec.count, summary.jobs, summary.done, summary.skipped, summary.failed,
                    summary.interrupted ? " (interrupted: run again with --resume)" : "",
                    summary.results_dir.c_str());
        return summary.interrupted ? 130 : (summary.failed > 0 ? 1 : 0);
      }
      const auto summary = haze::RunExperiment(exp);
      if (exp.dry_run) return 0;
      std::printf(
          "%d jobs: %d rendered, %d kept from before, %d failed%s\nresults: %s/results.json\nreport:  "
          "%s/report.html\n",
          summary.jobs, summary.done, summary.skipped, summary.failed,
          summary.interrupted ? " (interrupted: run again with --resume)" : "", summary.results_dir.c_str(),
          summary.results_dir.c_str());
      return summary.interrupted ? 130 : (summary.failed > 0 ? 1 : 0);
    }
    if (*merge) {
      merge_opts.progress = !quiet;
      merge_opts.cancel = &g_interrupted;
      std::signal(SIGINT, OnSignal);
      std::signal(SIGTERM, OnSignal);
      const auto summary = haze::RunMerge(merge_opts);
      if (summary.interrupted) return 130;
      std::printf("%d jobs merged\nresults: %s/results.json\nreport:  %s/report.html\n", summary.done,
                  summary.results_dir.c_str(), summary.results_dir.c_str());
      return 0;
    }
    if (*submit) {
      if (!task_list.empty()) submit_opts.tasks = haze::ParseTaskList(task_list, submit_opts.shards);
      const auto r = haze::SubmitSlurm(submit_opts);
      if (!submit_opts.dry_run)
        std::printf("submitted shard array %s (%s) and merge job %s (%s, afterok)\n", r.array_job_id.c_str(),
                    r.array_script.c_str(), r.merge_job_id.c_str(), r.merge_script.c_str());
      return 0;
    }
    if (*report) {
      haze::WriteReport(report_dir);
      std::printf("wrote %s/report.html\n", report_dir.c_str());
      return 0;
    }
    if (*compare) {
      const auto outcome = haze::CompareResults(cmp);
      std::fputs(outcome.table.c_str(), stdout);
      std::printf("%d compared, %d regressed, %d improved, %d without a counterpart (tolerance %.0f%%)\n",
                  outcome.compared, outcome.regressed, outcome.improved, outcome.missing,
                  100 * cmp.tolerance);
      return outcome.regressed > 0 ? 1 : 0;
    }
    if (*validate) {
      const nlohmann::json doc = haze::ReadJsonFile(validate_path);
      if (doc.is_object() && (doc.contains("methods") || doc.contains("scenes"))) {
        const auto manifest = haze::LoadManifest(validate_path);
        const auto jobs = haze::ExpandManifest(manifest);
        std::printf("%s: ok (manifest: %zu scenes, %zu methods, %zu jobs)\n", validate_path.c_str(),
                    manifest.scenes.size(), manifest.methods.size(), jobs.size());
        return 0;
      }
      const auto scene = haze::LoadScene(validate_path);
      std::printf("%s: ok (%zu shapes, %zu media, %zu lights, %dx%d)\n", validate_path.c_str(),
                  scene->shapes.size(), scene->media.size(), scene->lights.size(), scene->camera.width,
                  scene->camera.height);
      return 0;
    }
    if (*diff) {
      const auto a = haze::ReadExr(diff_a);
      const auto b = haze::ReadExr(diff_b);
      const auto d =
          haze::CompareLayers(haze::FindLayer(a, diff_layer, diff_a), haze::FindLayer(b, diff_layer, diff_b));
      std::printf("layer %s: MSE %.6g  relMSE %.6g  mean %.6g (image) %.6g (reference)\n", diff_layer.c_str(),
                  d.mse, d.rel_mse, d.mean_a, d.mean_b);
      return 0;
    }
  } catch (const haze::InputError& e) {
    spdlog::error("{}", e.what());
    return 2;  // bad input, as `haze tables`: nothing was rendered
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
