#include "jobs/report.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/film/image_io.h"
#include "engine/util/atomic_file.h"
#include "jobs/metrics.h"
#include "jobs/report_charts.h"
#include "jobs/report_images.h"

namespace haze {
namespace {

using nlohmann::json;
using namespace report;
namespace fs = std::filesystem;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool Positive(double v) { return std::isfinite(v) && v > 0; }

Results LoadResults(const fs::path& dir) {
  const fs::path file = dir / "results.json";
  const std::string name = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read '" + name + "': missing or unreadable");
  Results r;
  r.dir = dir;
  try {
    r.root = json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error("'" + name + "' is not valid JSON: " + e.what());
  }
  auto fail = [&](const std::string& pointer, const std::string& expected) {
    throw std::runtime_error("'" + name + "': " + pointer + ": expected " + expected);
  };
  if (!r.root.is_object()) fail("/", "an object");
  if (Str(r.root, "format") != "haze-results-1") fail("/format", "\"haze-results-1\"");
  for (const char* key : {"jobs", "references", "groups", "tables"}) {
    const json* list = Find(r.root, key);
    if (!list) continue;
    if (!list->is_array()) fail(std::string("/") + key, "an array");
    for (size_t i = 0; i < list->size(); ++i)
      if (!(*list)[i].is_object()) fail("/" + std::string(key) + "/" + std::to_string(i), "an object");
  }
  const json& jobs = Arr(r.root, "jobs");
  for (size_t i = 0; i < jobs.size(); ++i) {
    for (const char* key : {"id", "scene", "method", "status"}) {
      const json* v = Find(jobs[i], key);
      if (!v || !v->is_string()) fail("/jobs/" + std::to_string(i) + "/" + key, "a string");
    }
  }

  for (const json& l : Arr(r.root, "metric_layers"))
    if (l.is_string()) r.layers.push_back(l.get<std::string>());
  if (r.layers.empty()) r.layers.push_back("color");
  const double epsilon = Num(Obj(Obj(r.root, "manifest"), "metrics"), "epsilon");
  if (std::isfinite(epsilon) && epsilon >= 0) r.epsilon = epsilon;
  for (const json& t : Arr(r.root, "thresholds"))
    if (t.is_number()) r.thresholds.push_back(t.get<double>());

  std::map<std::string, const json*> references, group_of_job;
  for (const json& ref : Arr(r.root, "references")) references[Str(ref, "key")] = &ref;
  for (const json& g : Arr(r.root, "groups"))
    for (const json& id : Arr(g, "jobs"))
      if (id.is_string()) group_of_job[id.get<std::string>()] = &g;

  std::map<std::string, size_t> colors;  // Same method variant, same colour in every chart.
  for (const json& job : jobs) {
    const json& scene_sweep = Obj(job, "scene_sweep");
    const std::string scene = Str(job, "scene"), block_key = scene + "\n" + scene_sweep.dump();
    auto block = std::find_if(r.blocks.begin(), r.blocks.end(), [&](const Block& b) {
      return b.scene + "\n" + b.scene_sweep.dump() == block_key;
    });
    if (block == r.blocks.end()) {
      Block& b = r.blocks.emplace_back();
      b.scene = scene;
      b.scene_sweep = scene_sweep;
      b.label = scene + (scene_sweep.empty() ? "" : " (" + SweepLabel(scene_sweep) + ")");
      b.anchor = "block-" + std::to_string(r.blocks.size());
      block = r.blocks.end() - 1;
    }
    if (!block->reference) {
      const auto ref = references.find(Str(job, "reference"));
      if (ref != references.end()) block->reference = ref->second;
    }
    const json& method_sweep = Obj(job, "method_sweep");
    const std::string key = Str(job, "method") + "\n" + method_sweep.dump();
    auto variant = std::find_if(block->variants.begin(), block->variants.end(),
                                [&](const Variant& v) { return v.key == key; });
    if (variant == block->variants.end()) {
      Variant& v = block->variants.emplace_back();
      v.key = key;
      v.method = Str(job, "method");
      v.method_sweep = method_sweep;
      v.label = v.method + (method_sweep.empty() ? "" : " " + SweepLabel(method_sweep));
      v.color = colors.emplace(key, colors.size()).first->second;
      variant = block->variants.end() - 1;
    }
    variant->jobs.push_back(&job);
    if (!variant->group) {
      const auto g = group_of_job.find(Str(job, "id"));
      if (g != group_of_job.end()) variant->group = g->second;
    }
  }
  // A block whose jobs name no reference (yet) may still have one listed for its scene and sweep.
  for (Block& b : r.blocks) {
    for (const json& ref : Arr(r.root, "references"))
      if (!b.reference && Str(ref, "scene") == b.scene && Obj(ref, "sweep") == b.scene_sweep)
        b.reference = &ref;
  }
  return r;
}

// ---- Per-block sections.

struct VariantImage {
  const json* job = nullptr;
  LoadedImage image;
  std::vector<double> error;  // empty without a reference of the same size
};

std::string ImageSections(const Results& r, const Block& b) {
  const LoadedImage ref = b.reference ? LoadColor(r.dir, Str(*b.reference, "image"))
                                      : LoadedImage{std::nullopt, "no reference yet"};
  std::vector<VariantImage> images(b.variants.size());
  for (size_t i = 0; i < b.variants.size(); ++i) {
    const Variant& v = b.variants[i];
    for (const json* job : v.jobs) {  // The first seed that finished; else say why there is none.
      if (Str(*job, "status") != "done") continue;
      images[i] = {job, LoadColor(r.dir, Str(*job, "image")), {}};
      break;
    }
    if (!images[i].job) {
      const json& first = *v.jobs.front();
      const std::string status = Str(first, "status");
      images[i].image.problem = status == "failed" ? "failed: " + Str(first, "error") : status;
    }
    if (ref.color && images[i].image.color) {
      const ImageLayer &a = *images[i].image.color, &c = *ref.color;
      if (a.width == c.width && a.height == c.height)
        images[i].error = PixelErrors(a, c, r.epsilon);
      else
        images[i].image.problem = "size differs from the reference";
    }
  }
  double exposure = 0;
  if (ref.color) {
    exposure = AutoExposure(*ref.color);
  } else {
    for (const VariantImage& vi : images)
      if (vi.image.color) {
        exposure = AutoExposure(*vi.image.color);
        break;
      }
  }

  const std::string& layer = r.Primary();
  std::string html = "<h3>Final images</h3><p class=\"note\">Equal budget, first finished seed; exposure " +
                     EscapeHtml(FormatNumber(exposure)) + " stops (99th percentile of the " +
                     (ref.color ? "reference" : "first image") +
                     " at white); NaN/Inf pixels magenta.</p><div class=\"grid\">";
  std::string ref_caption = "<b>reference</b>";
  if (b.reference) {
    ref_caption += "<br>" + EscapeHtml(Str(*b.reference, "integrator")) + ", " +
                   EscapeHtml(FormatNumber(Num(*b.reference, "passes"))) + " passes";
  }
  html += Tile(ref.color ? ImgTag(EncodePng(*ref.color, exposure), ref.color->width, ref.color->height, 1,
                                  256, "reference")
                         : Placeholder(ref.problem),
               ref_caption);
  for (size_t i = 0; i < b.variants.size(); ++i) {
    const Variant& v = b.variants[i];
    const VariantImage& vi = images[i];
    std::string caption = "<b>" + EscapeHtml(v.label) + "</b>";
    if (vi.job) {
      caption += "<br>seed " + EscapeHtml(Str(*vi.job, "seed")) + ", relMSE (" + EscapeHtml(layer) + ") <b>" +
                 EscapeHtml(FormatNumber(FinalMetric(*vi.job, layer, "rel_mse"))) + "</b>";
    }
    if (v.GroupSeeds(layer) >= 2) {
      caption += "<br>mean of " + std::to_string(v.GroupSeeds(layer)) + " seeds " +
                 EscapeHtml(FormatNumber(v.GroupMetric(layer, "rel_mse")));
    }
    const ImageLayer* img = vi.image.color ? &*vi.image.color : nullptr;
    html += Tile(img ? ImgTag(EncodePng(*img, exposure), img->width, img->height, 1, 256, v.label)
                     : Placeholder(vi.image.problem),
                 caption);
  }
  html += "</div>";

  // Error maps on one shared scale (99th percentile over all methods) so they compare directly.
  std::vector<double> pooled;
  for (const VariantImage& vi : images)
    for (double e : vi.error)
      if (std::isfinite(e)) pooled.push_back(e);
  if (pooled.empty())
    return html + "<p class=\"note\">No error maps: no reference or no finished image yet.</p>";
  auto nth = pooled.begin() + static_cast<std::ptrdiff_t>(0.99 * (pooled.size() - 1));
  std::nth_element(pooled.begin(), nth, pooled.end());
  const double max_error = NiceCeil(*nth);
  html += "<h3>Relative error |image &minus; ref| / (|ref| + " + EscapeHtml(FormatNumber(r.epsilon)) +
          ")</h3>" + ColorBar(max_error, r.epsilon) + "<div class=\"grid\">";
  const VariantImage* first = nullptr;
  for (size_t i = 0; i < b.variants.size(); ++i) {
    const VariantImage& vi = images[i];
    if (vi.error.empty()) {
      html += Tile(Placeholder(vi.image.problem.empty() ? "no error map" : vi.image.problem),
                   EscapeHtml(b.variants[i].label));
      continue;
    }
    if (!first) first = &vi;
    const ImageLayer& img = *vi.image.color;
    double sum = 0;
    size_t finite = 0;
    for (double e : vi.error)
      if (std::isfinite(e)) sum += e, ++finite;
    std::string caption = "<b>" + EscapeHtml(b.variants[i].label) + "</b><br>mean " +
                          EscapeHtml(FormatNumber(finite ? sum / static_cast<double>(finite) : kNaN));
    if (finite < vi.error.size())
      caption += ", " + std::to_string(vi.error.size() - finite) + " NaN/Inf pixels";
    const std::vector<uint8_t> map = RelativeErrorMap(img, *ref.color, max_error, ErrorOptions(r.epsilon));
    html += Tile(ImgTag(EncodePngRgb8(img.width, img.height, map), img.width, img.height, 1, 256,
                        "error " + b.variants[i].label),
                 caption);
  }
  html += "</div>";

  // Crop: the quarter-size window where the first method's error map is brightest.
  const ImageLayer& fimg = *first->image.color;
  const int cw = std::max(1, fimg.width / 4), ch = std::max(1, fimg.height / 4);
  const auto [x0, y0] = WorstWindow(first->error, fimg.width, fimg.height, cw, ch, max_error);
  html += "<h3>Crops</h3><p class=\"note\">" + std::to_string(cw) + "&times;" + std::to_string(ch) +
          " pixels at (" + std::to_string(x0) + ", " + std::to_string(y0) +
          "), the window of largest mean relative error (capped at the scale maximum) of " +
          EscapeHtml(b.variants[static_cast<size_t>(first - images.data())].label) +
          ", at least 3&times;.</p><div class=\"grid\">";
  html +=
      Tile(ImgTag(EncodePng(Crop(*ref.color, x0, y0, cw, ch), exposure), cw, ch, 3, 160, "reference crop"),
           "<b>reference</b>");
  for (size_t i = 0; i < b.variants.size(); ++i) {
    if (images[i].error.empty()) continue;
    html += Tile(ImgTag(EncodePng(Crop(*images[i].image.color, x0, y0, cw, ch), exposure), cw, ch, 3, 160,
                        b.variants[i].label + " crop"),
                 "<b>" + EscapeHtml(b.variants[i].label) + "</b>");
  }
  return html + "</div>";
}

// Rows = scene-sweep points of one scene, columns = method variants; cells aggregate the seeds.
std::string StabilityMatrix(const Results& r, const std::string& scene) {
  std::vector<const Block*> rows;
  std::vector<std::pair<std::string, std::string>> columns;  // variant key, label
  std::vector<std::string> axes;                             // one header column per scene-sweep axis
  for (const Block& b : r.blocks) {
    if (b.scene != scene) continue;
    rows.push_back(&b);
    for (const auto& item : b.scene_sweep.items())
      if (std::find(axes.begin(), axes.end(), item.key()) == axes.end()) axes.push_back(item.key());
    for (const Variant& v : b.variants)
      if (std::none_of(columns.begin(), columns.end(), [&](const auto& c) { return c.first == v.key; }))
        columns.push_back({v.key, v.label});
  }
  const std::string& layer = r.Primary();
  std::string html =
      "<h3>Stability: " + EscapeHtml(scene) +
      "</h3><p class=\"note\">Per cell over seeds: finished jobs, largest NaN/Inf pixel fraction (" +
      EscapeHtml(layer) +
      "), fireflies (ff) and discarded NaN/Inf samples (disc) summed. Hover a failed cell for the error.</p>"
      "<table class=\"stability\"><tr>";
  for (const std::string& axis : axes) html += "<th>" + EscapeHtml(axis) + "</th>";
  for (const auto& c : columns) html += "<th>" + EscapeHtml(c.second) + "</th>";
  html += "</tr>";
  for (const Block* b : rows) {
    html += "<tr>";
    for (const std::string& axis : axes) {
      const json* value = Find(b->scene_sweep, axis);
      // Appended piecewise: GCC 12 warns (-Wrestrict, a false positive) on "<th>" + std::string&&.
      html += "<th>";
      if (value) html += EscapeHtml(value->is_string() ? value->get<std::string>() : value->dump());
      html += "</th>";
    }
    for (const auto& c : columns) {
      const auto v = std::find_if(b->variants.begin(), b->variants.end(),
                                  [&](const Variant& x) { return x.key == c.first; });
      if (v == b->variants.end()) {
        html += "<td class=\"absent\">&ndash;</td>";
        continue;
      }
      int done = 0, failed = 0;
      double nan_fraction = 0, fireflies = 0, discarded = 0;
      std::string errors;
      for (const json* job : v->jobs) {
        const std::string status = Str(*job, "status");
        if (status == "failed") {
          ++failed;
          if (!errors.empty()) errors += '\n';
          errors += Str(*job, "id");
          errors += ": ";
          errors += Str(*job, "error");
        }
        if (status != "done") continue;
        ++done;
        const double nf = FinalMetric(*job, layer, "nan_fraction"),
                     ff = FinalMetric(*job, layer, "fireflies");
        const double ds = Num(*job, "discarded_samples");
        if (std::isfinite(nf)) nan_fraction = std::max(nan_fraction, nf);
        if (std::isfinite(ff)) fireflies += ff;
        if (std::isfinite(ds)) discarded += ds;
      }
      const bool suspicious = nan_fraction > 0 || discarded > 0;
      const char* cls = failed                                    ? "failed"
                        : done < static_cast<int>(v->jobs.size()) ? "pending"
                        : suspicious                              ? "warn"
                                                                  : "ok";
      html += std::string("<td class=\"") + cls + "\" data-status=\"" + cls + "\"" +
              (errors.empty() ? "" : " title=\"" + EscapeHtml(errors) + "\"") + "><b>" +
              std::to_string(done) + "/" + std::to_string(v->jobs.size()) + "</b>" +
              (failed ? " " + std::to_string(failed) + " failed" : "") + " &middot; NaN " +
              EscapeHtml(FormatNumber(100 * nan_fraction)) + "% &middot; ff " +
              EscapeHtml(FormatNumber(fireflies)) + " &middot; disc " + EscapeHtml(FormatNumber(discarded)) +
              "</td>";
    }
    html += "</tr>";
  }
  return html + "</table>";
}

std::string Row(const std::vector<std::string>& cells, const char* tag = "td") {
  std::string html = "<tr>";
  for (const std::string& c : cells) html += std::string("<") + tag + ">" + EscapeHtml(c) + "</" + tag + ">";
  return html + "</tr>";
}

std::string YesNo(const json& j, const char* key) {
  const json* v = Find(j, key);
  return v && v->is_boolean() ? (v->get<bool>() ? "yes" : "no") : "";
}

std::string Header(const Results& r) {
  const json& root = r.root;
  std::map<std::string, int> counts;
  for (const json& job : Arr(root, "jobs")) ++counts[Str(job, "status")];
  const json& machine = Obj(root, "machine");
  const json& budget = Obj(root, "budget");
  std::string budget_text;
  if (Positive(Num(budget, "seconds"))) budget_text = FormatNumber(Num(budget, "seconds")) + " s per job";
  if (Positive(Num(budget, "passes")))
    budget_text +=
        (budget_text.empty() ? "" : ", ") + FormatNumber(Num(budget, "passes")) + " passes per job";
  std::string thresholds, layers;
  for (double t : r.thresholds) thresholds += (thresholds.empty() ? "" : ", ") + FormatNumber(t);
  for (const std::string& l : r.layers) layers += (layers.empty() ? "" : ", ") + l;
  const std::string name = Str(root, "name");
  std::string html = "<h1>" + EscapeHtml(name.empty() ? "haze experiment" : name) + "</h1>";
  if (!Str(root, "description").empty()) html += "<p>" + EscapeHtml(Str(root, "description")) + "</p>";
  html += "<table class=\"kv\">";
  const std::vector<std::pair<std::string, std::string>> rows = {
      {"haze version", Str(root, "haze_version")},
      {"machine", Str(machine, "hostname") + ", " + Str(machine, "cpu") + ", " + Str(machine, "cores") +
                      " cores, " + Str(machine, "os")},
      {"started", Str(root, "started_at")},
      {"updated", Str(root, "updated_at")},
      {"budget", budget_text},
      {"metric layers", layers + " (mask " + Str(root, "mask") + ")"},
      {"relMSE thresholds", thresholds},
      {"manifest file", Str(root, "manifest_file")},
  };
  for (const auto& [key, value] : rows)
    html += "<tr><th>" + EscapeHtml(key) + "</th><td>" + EscapeHtml(value) + "</td></tr>";
  if (const json* sharding = Find(root, "sharding"))  // merged shards: how work and time were split
    html += "<tr><th>shards</th><td data-sharding>" + EscapeHtml(Str(*sharding, "summary")) + "</td></tr>";
  html += "<tr><th>jobs</th><td class=\"counts\"><span data-count=\"done\">" +
          std::to_string(counts["done"]) + " done</span>, <span data-count=\"failed\">" +
          std::to_string(counts["failed"]) + " failed</span>, <span data-count=\"pending\">" +
          std::to_string(counts["pending"]) + " pending</span> of " +
          std::to_string(Arr(root, "jobs").size()) + "</td></tr></table>";
  if (const json* manifest = Find(root, "manifest"))
    html += "<details><summary>manifest</summary><pre>" + EscapeHtml(manifest->dump(2)) + "</pre></details>";
  html += "<nav><b>Scenes:</b>";
  for (const Block& b : r.blocks) html += " <a href=\"#" + b.anchor + "\">" + EscapeHtml(b.label) + "</a>";
  return html + "</nav>";
}

std::string Appendix(const Results& r) {
  std::string html;
  const json& tables = Arr(r.root, "tables");
  if (!tables.empty()) {  // Only table methods build them.
    html += "<h2>Tables</h2><table class=\"list\">" +
            Row({"job", "source", "albedo", "g", "m", "extent [mfp]", "photons", "time [s]", "size [bytes]",
                 "codec error", "statistical error", "from cache"},
                "th");
    for (const json& t : tables) {
      html += Row({Str(t, "job"), Str(t, "source"), FormatNumber(Num(t, "albedo")), FormatNumber(Num(t, "g")),
                   Str(t, "min_order"), FormatNumber(Num(t, "extent")), Str(t, "photons"),
                   FormatNumber(Num(t, "seconds")), Str(t, "bytes"), FormatNumber(Num(t, "codec_error")),
                   FormatNumber(Num(t, "statistical_error")), YesNo(t, "from_cache")});
    }
    html += "</table>";
  }
  html += "<h2>References</h2>";
  const json& refs = Arr(r.root, "references");
  if (refs.empty()) html += "<p class=\"note\">No references yet.</p>";
  html += "<table class=\"list\">" + Row({"scene", "sweep", "integrator", "passes", "render time [s]",
                                          "rel. variance", "cache hit", "key"},
                                         "th");
  for (const json& ref : refs) {
    html += Row({Str(ref, "scene"), SweepLabel(Obj(ref, "sweep")), Str(ref, "integrator"), Str(ref, "passes"),
                 FormatNumber(Num(ref, "render_seconds")), FormatNumber(Num(ref, "rel_variance")),
                 YesNo(ref, "from_cache"), Str(ref, "key")});
  }
  html += "</table><details><summary>All jobs</summary><table class=\"list\">" +
          Row({"id", "status", "passes", "render time [s]", "final relMSE (" + r.Primary() + ")", "discarded",
               "error"},
              "th");
  for (const json& job : Arr(r.root, "jobs")) {
    html +=
        Row({Str(job, "id"), Str(job, "status"), Str(job, "passes"), FormatNumber(Num(job, "render_seconds")),
             FormatNumber(FinalMetric(job, r.Primary(), "rel_mse")), Str(job, "discarded_samples"),
             Str(job, "error")});
  }
  return html + "</table></details>";
}

// The Content-Security-Policy makes the browser refuse anything not embedded in the file, and the
// script reports every load or script error (and CSP violation) as a banner and as attributes on
// <html>, so a broken report is visible to readers and detectable by tests.
constexpr const char* kHead = R"(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'">
<meta name="viewport" content="width=device-width, initial-scale=1">
<script>
(function () {
  var problems = [];
  function report(text) {
    problems.push(text);
    document.documentElement.setAttribute('data-report-errors', problems.join(' | '));
  }
  window.addEventListener('error', function (e) {
    var t = e.target;
    report(t && t !== window && t.tagName ? 'cannot load <' + t.tagName.toLowerCase() + '>' : String(e.message));
  }, true);
  document.addEventListener('securitypolicyviolation', function (e) { report('blocked ' + e.blockedURI); });
  window.addEventListener('load', function () {
    document.documentElement.setAttribute('data-report-loaded', problems.length ? 'errors' : 'ok');
    if (!problems.length) return;
    var banner = document.createElement('p');
    banner.className = 'problems';
    banner.textContent = 'This report did not display correctly: ' + problems.join('; ');
    document.body.insertBefore(banner, document.body.firstChild);
  });
})();
</script>
<style>
body { font: 14px/1.4 sans-serif; margin: 1.5em; color: #222; max-width: 1540px; }
h2 { border-bottom: 1px solid #ccc; margin-top: 2em; }
.note { color: #666; font-size: 12px; }
.problems { background: #fdd; border: 1px solid #c33; padding: 0.5em; }
table { border-collapse: collapse; }
th, td { border: 1px solid #ddd; padding: 2px 8px; text-align: left; vertical-align: top; font-size: 13px; }
table.kv th { background: #f4f4f4; }
.grid { display: flex; flex-wrap: wrap; gap: 10px; align-items: flex-start; }
figure.tile { margin: 0; font-size: 12px; max-width: 100%; }
img.px { image-rendering: pixelated; image-rendering: crisp-edges; display: block; max-width: 100%; height: auto; }
.placeholder { width: 256px; height: 160px; background: repeating-linear-gradient(45deg, #eee, #eee 8px, #f8f8f8 8px, #f8f8f8 16px);
  border: 1px dashed #aaa; display: flex; align-items: center; justify-content: center; text-align: center; color: #777;
  overflow: hidden; overflow-wrap: anywhere; padding: 0 8px; box-sizing: border-box; }
.colorbar { display: flex; align-items: center; gap: 6px; font-size: 12px; margin-bottom: 6px; }
svg.chart { max-width: 100%; height: auto; display: block; margin: 8px 0; }
.charts { display: flex; flex-wrap: wrap; column-gap: 16px; }
table.stability td, table.stability th { white-space: nowrap; font-size: 12px; padding: 1px 6px; }
table.stability td.ok { background: #d9f2d9; } table.stability td.warn { background: #fff1b8; }
table.stability td.failed { background: #f7c6c6; } table.stability td.pending { background: #eee; color: #777; }
pre { background: #f7f7f7; padding: 8px; overflow: auto; font-size: 12px; }
nav a { margin-right: 0.8em; }
</style>
)";

std::string Document(Results& r) {
  std::string html = kHead;
  html += "<title>" + EscapeHtml(Str(r.root, "name")) + " - haze report</title></head><body>";
  html += Header(r);
  std::vector<std::string> scenes;
  for (const Block& b : r.blocks) {
    html += "<section class=\"scene\" id=\"" + b.anchor + "\"><h2>" + EscapeHtml(b.label) + "</h2>";
    html += ImageSections(r, b);
    html +=
        "<h3>Error vs time</h3><p class=\"note\">With several seeds: the mean over seeds (resampled "
        "log-log on common times) and a min..max band.</p>";
    html += "<div class=\"charts\">";
    for (const std::string& layer : r.layers) html += ErrorVsTimeChart(r, b, layer);
    html += "</div><h3>Speed vs accuracy</h3>" + SpeedVsAccuracyChart(r, b);
    const std::vector<std::string> axis_charts = MethodAxisCharts(r, b);
    if (!axis_charts.empty()) html += "<h3>Error vs method parameter</h3>";
    html += "<div class=\"charts\">";
    for (const std::string& chart : axis_charts) html += chart;
    html += "</div>";
    html += "</section>";
    if (std::find(scenes.begin(), scenes.end(), b.scene) == scenes.end()) scenes.push_back(b.scene);
  }
  std::string stability;
  for (const std::string& scene : scenes) {
    const bool swept = std::any_of(r.blocks.begin(), r.blocks.end(), [&](const Block& b) {
      return b.scene == scene && !b.scene_sweep.empty();
    });
    if (swept) stability += StabilityMatrix(r, scene);
  }
  if (!stability.empty()) html += "<h2 id=\"stability\">Stability</h2>" + stability;
  html += Appendix(r);
  html += "<p class=\"note\">Written by haze " + EscapeHtml(Str(r.root, "haze_version")) +
          " from results.json.</p>";
  return html + "</body></html>\n";
}

}  // namespace

void WriteReport(const fs::path& results_dir) {
  Results results = LoadResults(results_dir);
  WriteTextAtomically(results_dir / "report.html", Document(results));
}

}  // namespace haze
