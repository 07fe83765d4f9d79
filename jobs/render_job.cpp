#include "jobs/render_job.h"

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <stdexcept>

#include <spdlog/spdlog.h>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include "engine/film/film_file.h"
#include "engine/film/image_io.h"
#include "engine/util/atomic_file.h"
#include "engine/util/hash.h"
#include "engine/util/progress.h"
#include "engine/util/version.h"
#include "integrators/registry.h"
#include "mstables/table_file.h"
#include "mstables/table_set.h"

namespace haze {

namespace fs = std::filesystem;

std::string SidecarPath(const std::string& exr_path) { return fs::path(exr_path).replace_extension(".json"); }
std::string PreviewPath(const std::string& exr_path) { return fs::path(exr_path).replace_extension(".png"); }

namespace {

// What a time budget leaves for rendering once the tables stage is charged
// to it; never 0, so a job whose tables ate its budget still renders a pass.
double ChargedSeconds(double budget, double table_seconds) { return std::max(1e-9, budget - table_seconds); }

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

// What the tables stage made: counts, then each distinct table and gain.
nlohmann::json TablesJson(const TableSet& tables) {
  nlohmann::json list = nlohmann::json::array(), gains = nlohmann::json::array();
  for (const TableRecord& t : tables.table_records()) {
    const TableDefinition& d = t.definition;
    list.push_back({{"source", SourceName(d.source)},
                    {"albedo", d.albedo},
                    {"g", d.g},
                    {"min_order", d.min_order},
                    {"extent", d.grid.extent},
                    {"photons", d.photons},
                    {"from_cache", !t.built},
                    {"seconds", t.seconds},
                    {"bytes", t.file_bytes},
                    {"codec_error", t.codec_error},
                    {"statistical_error", t.statistical_error},
                    {"file", t.path}});
  }
  for (const GainRecord& r : tables.gain_records())
    gains.push_back({{"albedo", r.definition.albedo},
                     {"g", r.definition.g},
                     {"min_order", r.definition.min_order},
                     {"ior", r.definition.eta},
                     {"extent", r.definition.extent},
                     {"photons", r.definition.photons},
                     {"from_cache", !r.built},
                     {"seconds", r.seconds},
                     {"relative_error", r.relative_error}});
  return {{"built", tables.tables_built()},
          {"from_cache", tables.tables_loaded()},
          {"list", list},
          {"gains", gains}};
}

nlohmann::json MakeSidecar(const RenderRequest& req, const Scene& scene, const IntegratorParams& params,
                           const Film& film, const PipelineStats& stats, int threads, bool final_output,
                           const TableSet* tables, const Integrator& integrator) {
  const std::string params_text = params.ToJson().dump();
  nlohmann::json j;
  j["version"] = kVersion;
  j["scene"] = req.scene_path;
  j["scene_hash"] = Hex64(scene.hash);
  j["integrator"] = req.integrator;
  j["params"] = params.ToJson();
  j["params_hash"] = Hex64(Xxh64(params_text));
  j["seed"] = req.seed;
  j["first_pass"] = req.first_pass;
  j["passes"] = film.passes();
  j["spp"] = film.passes();  // one camera sample per pixel per pass
  j["width"] = film.layout().width();
  j["height"] = film.layout().height();
  j["order_layers"] = film.layout().order_buckets();
  j["budget"] = {
      {"passes", req.budget.passes}, {"seconds", req.budget.seconds}, {"charge_tables", req.charge_tables}};
  if (req.budget.cpu_seconds > 0) j["budget"]["cpu_seconds"] = req.budget.cpu_seconds;
  if (req.charge_tables && tables && req.budget.seconds > 0)
    j["render_budget_seconds"] = ChargedSeconds(req.budget.seconds, tables->seconds());
  if (req.charge_tables && tables && req.budget.cpu_seconds > 0)
    j["render_budget_cpu_seconds"] = ChargedSeconds(req.budget.cpu_seconds, tables->seconds() * threads);
  j["wall_seconds"] = stats.render_seconds;
  j["cpu_seconds"] = stats.cpu_seconds;
  j["checkpoint_seconds"] = stats.checkpoint_seconds;
  j["table_seconds"] = tables ? tables->seconds() : 0.0;
  if (tables) j["tables"] = TablesJson(*tables);
  if (nlohmann::json integrator_stats = integrator.Stats(); !integrator_stats.is_null())
    j["integrator_stats"] = std::move(integrator_stats);
  for (auto it = req.sidecar_extra.begin(); it != req.sidecar_extra.end(); ++it) j[it.key()] = it.value();
  j["threads"] = threads;
  j["discarded_samples"] = film.discarded();  // NaN/Inf contributions left out of the image
  j["interrupted"] = stats.cancelled;
  j["complete"] = final_output;
  j["written_at"] = UtcNow();
  std::vector<std::string> layers;
  for (int l = 0; l < film.layout().num_layers(); ++l) layers.push_back(film.layout().LayerName(l));
  layers.push_back("variance");
  j["layers"] = layers;
  return j;
}

}  // namespace

void WriteRenderOutputs(const std::string& exr_path, const Film& film, const nlohmann::json& sidecar,
                        double png_exposure) {
  ImageFile image;
  image.layers = film.ToImageLayers();
  for (const char* key : {"version", "scene_hash", "integrator", "params_hash", "seed", "passes", "spp",
                          "wall_seconds", "cpu_seconds"}) {
    const auto& v = sidecar.at(key);
    image.attributes[std::string("haze.") + key] = v.is_string() ? v.get<std::string>() : v.dump();
  }
  image.attributes["haze.params"] = sidecar.at("params").dump();
  WriteExr(exr_path, image);
  // An earlier sidecar and preview describe an EXR that is gone: they must not outlive a failure below (a
  // full disk) and pass for the new EXR's.
  std::error_code ignored;
  fs::remove(SidecarPath(exr_path), ignored);
  fs::remove(PreviewPath(exr_path), ignored);
  WritePngPreview(PreviewPath(exr_path), image.layers[size_t(kColorLayer)], png_exposure);
  // The sidecar goes last: its presence with "complete" says the EXR is whole.
  WriteTextAtomically(SidecarPath(exr_path), sidecar.dump(2) + "\n");
}

namespace {

void WriteOutputs(const RenderRequest& req, const Film& film, const nlohmann::json& sidecar) {
  if (!req.film_output.empty())
    WriteFilmFile(req.film_output, film, sidecar);
  else
    WriteRenderOutputs(req.output, film, sidecar, req.png_exposure);
}

}  // namespace

RenderResult RunRender(const RenderRequest& req) {
  if (req.output.empty()) throw std::invalid_argument("no output path given (-o OUT.exr)");
  if (fs::path(req.output).extension() != ".exr")
    throw std::invalid_argument("output must end in .exr: " + req.output);
  if (!req.film_output.empty() && fs::path(req.film_output).extension() != ".hzf")
    throw std::invalid_argument("film output must end in .hzf: " + req.film_output);
  if (req.order_layers < 1 || req.order_layers > 64)
    throw std::invalid_argument("order layers must be in [1, 64]");

  // Everything that can be wrong with the inputs fails here, before any output.
  const IntegratorEntry& entry = FindIntegrator(req.integrator);
  const IntegratorParams params = ResolveParams(entry, req.params);
  auto scene = req.scene_json ? ParseScene(*req.scene_json, req.scene_path, req.scene_base_dir)
                              : LoadScene(req.scene_path);

  // The output folder too: a path that cannot be written fails before the render, not after it.
  const fs::path out_dir = fs::absolute(req.output).parent_path();
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec || !fs::is_directory(out_dir))
    throw std::runtime_error("cannot create the output directory " + out_dir.string() + ": " +
                             (ec ? ec.message() : "not a directory"));

  const int threads = req.threads > 0 ? req.threads : tbb::info::default_concurrency();
  tbb::global_control parallelism(tbb::global_control::max_allowed_parallelism, size_t(threads));

  RenderSettings settings;
  settings.seed = req.seed;
  settings.layout = FilmLayout(scene->camera.width, scene->camera.height, req.order_layers,
                               entry.uses_ms_tables, entry.extra_layers);
  settings.min_order = params.Int("min_order");
  settings.max_order = params.Int("max_order");

  // The tables stage: once, before the first pass, timed apart.
  std::unique_ptr<TableSet> tables;
  if (entry.uses_ms_tables) {
    const TableOptions table_options = TableOptionsFor(entry, params);
    TableCache cache(DefaultTableCacheDir());
    ProgressBar table_bar("tables", req.progress);
    tables = std::make_unique<TableSet>(*scene, table_options, cache, [&](int64_t done, int64_t total) {
      table_bar.Update(double(done) / double(total), std::to_string(done) + " photons");
    });
    table_bar.Finish(
        std::to_string(tables->num_tables()) + " tables" +
        (tables->num_gains() ? ", " + std::to_string(tables->num_gains()) + " halfspace gains" : ""));
    settings.tables = tables.get();
  }
  auto integrator = entry.factory(*scene, settings, params);

  Film film(settings.layout,
            req.accumulation_block > 0 ? req.accumulation_block : AccumulationBlock(req.budget));
  PipelineOptions options;
  options.budget = req.budget;
  if (req.charge_tables && tables && req.budget.seconds > 0)  // equal time including precomputation
    options.budget.seconds = ChargedSeconds(req.budget.seconds, tables->seconds());
  if (req.charge_tables && tables && req.budget.cpu_seconds > 0)  // the tables held every thread
    options.budget.cpu_seconds = ChargedSeconds(req.budget.cpu_seconds, tables->seconds() * threads);
  options.first_pass = req.first_pass;
  options.checkpoint_interval = req.checkpoint_interval;
  options.checkpoint_seconds = req.checkpoint_seconds;
  options.checkpoint_passes = req.checkpoint_passes;
  options.cancel = req.cancel;

  spdlog::info("rendering {} with {} ({}x{}, {} threads, seed {})", req.scene_path, req.integrator,
               settings.layout.width(), settings.layout.height(), threads, req.seed);
  ProgressBar bar(req.integrator, req.progress);
  auto progress = [&](const PipelineStats& s) {
    const double fraction = req.budget.passes > 0    ? double(s.passes) / double(req.budget.passes)
                            : req.budget.seconds > 0 ? s.render_seconds / req.budget.seconds
                                                     : s.cpu_seconds / req.budget.cpu_seconds;
    bar.Update(fraction, std::to_string(s.passes) + " passes");
  };
  nlohmann::json measured = nlohmann::json::array();
  auto checkpoint = [&](const Film& f, const PipelineStats& s) {
    if (req.measure) {
      measured.push_back(req.measure(f, s, false));
    } else {
      WriteOutputs(req, f, MakeSidecar(req, *scene, params, f, s, threads, false, tables.get(), *integrator));
    }
    spdlog::debug("checkpoint at {} passes", s.passes);
  };

  RenderResult result;
  result.stats = RunPipeline(*integrator, options, film, checkpoint, progress);
  bar.Finish(std::to_string(result.stats.passes) + " passes");
  if (result.stats.cancelled)
    spdlog::warn("interrupted after {} passes; writing what is complete", film.passes());
  if (film.discarded() > 0)
    spdlog::warn("{} non-finite (NaN/Inf) contributions were discarded; the sidecar records the count",
                 film.discarded());

  result.sidecar = MakeSidecar(req, *scene, params, film, result.stats, threads, !result.stats.cancelled,
                               tables.get(), *integrator);
  if (req.measure) {
    result.sidecar["checkpoints"] = measured;
    result.sidecar["final"] = req.measure(film, result.stats, true);
  }
  WriteOutputs(req, film, result.sidecar);
  result.exr_path = req.output;
  result.json_path = SidecarPath(req.output);
  result.png_path = PreviewPath(req.output);
  return result;
}

}  // namespace haze
