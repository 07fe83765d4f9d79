#include "jobs/tables_command.h"

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <stdexcept>

#include <spdlog/spdlog.h>
#include <tbb/global_control.h>
#include <CLI/CLI.hpp>

#include "engine/core/rng.h"
#include "engine/film/image_io.h"
#include "engine/util/progress.h"
#include "mstables/table_builder.h"
#include "mstables/table_cache.h"
#include "mstables/table_codec.h"
#include "mstables/table_file.h"

namespace haze {
namespace {

namespace fs = std::filesystem;

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

// t.hzt -> t.point.hzt: both tables of one material side by side.
std::string WithSourceSuffix(const std::string& path, SourceType source) {
  const fs::path p(path);
  return (p.parent_path() / (p.stem().string() + "." + SourceName(source) + p.extension().string())).string();
}

// ---- what build and info print -----------------------------------------------------------------

void PrintDefinition(const TableDefinition& d) {
  std::printf(
      "%s table: albedo %.9g, g %.9g, m %d, extent %.9g mfp, grid %dx%dx%dx%d (rho z cos phi), "
      "%" PRId64 " photons, seed %" PRIu64 "\n",
      SourceName(d.source), d.albedo, d.g, d.min_order, d.grid.extent, d.grid.n_rho, d.grid.n_z, d.grid.n_cos,
      d.grid.n_phi, d.photons, d.seed);
}

void PrintBuild(const TableDefinition& d, const TableBuildStats& s) {
  std::printf(
      "  build      %.2f s, %.4g photons/s, statistical error %.3g%% (RMS standard error / RMS value)\n",
      s.seconds, s.seconds > 0 ? double(d.photons) / s.seconds : 0.0, 100 * s.relative_error);
  // The closed form the table must meet (PHYSICS.md): a build that misses it
  // by many standard errors is wrong, not noisy.
  const double total = s.inside_integral + s.outside_integral + s.dropped_integral;
  const double expected = ExpectedIntegral(d);
  std::printf(
      "  energy     inside %.6g + outside %.6g + dropped %.6g = %.6g +- %.2g; expected %.6g "
      "(%+.3g%%, %+.2f standard errors)\n",
      s.inside_integral, s.outside_integral, s.dropped_integral, total, s.total_se, expected,
      100 * (total / expected - 1), s.total_se > 0 ? (total - expected) / s.total_se : 0.0);
}

void PrintCodecAndFile(const TableFileInfo& info, const std::string& path) {
  std::printf("  codec      RMS error %.3g%% at tolerance %.3g%%, %" PRId64 " coefficients\n",
              100 * info.rms_relative_error, 100 * info.tolerance, info.coefficients);
  std::printf("  file       %s: %" PRId64 " bytes (header %" PRId64 ", payload %" PRId64
              " bytes, zstd %" PRId64 " bytes, %.3g:1)\n",
              path.c_str(), info.file_bytes, info.payload_offset, info.uncompressed_bytes,
              info.compressed_bytes, double(info.uncompressed_bytes) / double(info.compressed_bytes));
}

// Size against error: the freshly built table encoded at each tolerance.
// "table" is the codec's RMS error over all entries relative to their RMS
// value (Parseval, against the uncompressed table); "lookups" the same
// measure of quadrilinear lookups at random points, uniform in the grid's
// coordinates (so weighted as the grid spends its resolution: toward the
// source and the axis), which is what an integrator reads.
void PrintSizeVsError(const MsTable& table, const TableBuildStats& stats,
                      const std::vector<double>& tolerances) {
  const TableDefinition& d = table.definition();
  const TableGrid& g = d.grid;
  constexpr int kProbes = 1 << 16;
  struct Probe {
    double rho, z, cos_theta, phi, factor;
  };
  std::vector<Probe> probes(kProbes);
  Rng rng(0x5eed, 0, 0);
  for (Probe& p : probes) {
    const double u = rng.Uniform(), v = 2 * rng.Uniform() - 1;
    p.rho = g.extent * u * u;
    p.z = g.extent * v * std::abs(v);
    p.cos_theta = 2 * rng.Uniform() - 1;
    p.phi = kPi * rng.Uniform();
    p.factor = SingularFactor(d.source, d.min_order, p.rho, p.z);
  }
  std::vector<double> exact(kProbes);
  for (size_t i = 0; i < probes.size(); ++i) {
    const Probe& p = probes[i];
    exact[i] = p.factor * table.Evaluate(p.rho, p.z, p.cos_theta, p.phi);
  }
  std::printf(
      "  size vs error (statistical error %.3g%%; errors are RMS over all entries / random lookups, "
      "relative to the RMS value, against the uncompressed table)\n"
      "    tolerance  coefficients/cell      bytes  table error  lookup error\n",
      100 * stats.relative_error);
  for (const double tolerance : tolerances) {
    const EncodedTable encoded = EncodeTable(table, tolerance);
    const MsTable decoded = DecodeTable(d, encoded.bytes);
    double err2 = 0, value2 = 0;
    for (size_t i = 0; i < probes.size(); ++i) {
      const Probe& p = probes[i];
      const double e = p.factor * decoded.Evaluate(p.rho, p.z, p.cos_theta, p.phi) - exact[i];
      err2 += e * e;
      value2 += exact[i] * exact[i];
    }
    std::printf("    %8.3g%%  %17.2f  %9" PRId64 "  %10.3g%%  %11.3g%%\n", 100 * tolerance,
                double(encoded.coefficients) / double(g.num_cells()), CompressedPayloadBytes(encoded),
                100 * encoded.rms_relative_error, value2 > 0 ? 100 * std::sqrt(err2 / value2) : 0.0);
    std::fflush(stdout);
  }
}

// ---- build ---------------------------------------------------------------------------------------

std::vector<TableDefinition> BuildDefinitions(const TablesArgs& a) {
  std::vector<SourceType> sources;
  const std::string source = Lower(a.source);
  if (source == "point" || source == "both") sources.push_back(SourceType::kPoint);
  if (source == "segment" || source == "both") sources.push_back(SourceType::kSegment);
  if (sources.empty())
    throw std::invalid_argument("--source: expected point, segment or both, got \"" + a.source + "\"");
  if (!(a.tolerance > 0 && a.tolerance < 1))
    throw std::invalid_argument("--tolerance: expected a value in (0, 1), got " +
                                std::to_string(a.tolerance));
  for (const double t : a.sweep)
    if (!(t > 0 && t < 1))
      throw std::invalid_argument("--sweep: expected tolerances in (0, 1), got " + std::to_string(t));
  if (a.threads < 0)
    throw std::invalid_argument("--threads: expected >= 0, got " + std::to_string(a.threads));
  std::vector<TableDefinition> defs;
  for (const SourceType s : sources) {
    TableDefinition d;
    d.source = s;
    d.albedo = a.albedo;
    d.g = a.g;
    d.min_order = a.order;
    d.grid.extent = a.extent;
    if (!a.grid.empty()) {
      d.grid.n_rho = a.grid[0];
      d.grid.n_z = a.grid[1];
      d.grid.n_cos = a.grid[2];
      d.grid.n_phi = a.grid[3];
    }
    d.photons = a.photons;
    d.seed = a.seed;
    ValidateDefinition(d);  // every table checked before any is built
    defs.push_back(d);
  }
  return defs;
}

int RunBuild(const TablesArgs& a, bool quiet) {
  const std::vector<TableDefinition> defs = BuildDefinitions(a);
  std::optional<tbb::global_control> parallelism;
  if (a.threads > 0) parallelism.emplace(tbb::global_control::max_allowed_parallelism, size_t(a.threads));
  std::optional<TableCache> cache;
  if (a.output.empty()) cache.emplace(DefaultTableCacheDir());
  if (cache && !a.sweep.empty())
    throw std::invalid_argument("--sweep needs -o: it reports on a freshly built table, not a cached one");

  for (const TableDefinition& def : defs) {
    PrintDefinition(def);
    std::fflush(stdout);
    ProgressBar bar(std::string(SourceName(def.source)) + " table", !quiet);
    const TableProgress progress = [&](int64_t done, int64_t total) {
      bar.Update(double(done) / double(total),
                 std::to_string(done) + "/" + std::to_string(total) + " photons");
    };
    std::string path;
    if (cache) {
      path = cache->PathFor(def, a.tolerance);
      bool built = false;
      cache->GetOrBuild(def, a.tolerance, &built, progress);
      bar.Finish(built ? "built" : "in the cache");
      std::printf("  cache      %s %s\n", built ? "wrote" : "up to date:", path.c_str());
    } else {
      path = defs.size() > 1 ? WithSourceSuffix(a.output, def.source) : a.output;
      TableBuildStats stats;
      const MsTable table = BuildTable(def, &stats, progress);
      bar.Finish(std::to_string(def.photons) + " photons");
      PrintBuild(def, stats);
      std::fflush(stdout);
      const auto start = std::chrono::steady_clock::now();
      const EncodedTable encoded = EncodeTable(table, a.tolerance);  // within tolerance of the table itself
      const double encode_seconds = Seconds(start);
      WriteTableFile(path, table, stats, encoded, a.tolerance);
      std::printf("  timing     encoded in %.2f s, compressed and written in %.2f s\n", encode_seconds,
                  Seconds(start) - encode_seconds);
      if (!a.sweep.empty()) PrintSizeVsError(table, stats, a.sweep);
    }
    const TableFileInfo info = ReadTableFileInfo(path);
    if (cache) PrintBuild(def, info.stats);
    PrintCodecAndFile(info, path);
    std::fflush(stdout);
  }
  return 0;
}

// ---- info ----------------------------------------------------------------------------------------

void RequireFile(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw std::invalid_argument(path + ": no such table file");
}

int RunInfo(const TablesArgs& a) {
  RequireFile(a.file);
  const TableFileInfo info = ReadTableFileInfo(a.file);
  std::printf("%s: haze table file, format %d, written by haze %s\n", a.file.c_str(), info.format_version,
              info.haze_version.c_str());
  PrintDefinition(info.definition);
  PrintBuild(info.definition, info.stats);
  PrintCodecAndFile(info, a.file);
  std::printf("  key        %s\n", DefinitionKey(info.definition, info.tolerance).c_str());
  // The header alone proves little: verify and decode the payload too.
  try {
    ReadTableFile(a.file);
  } catch (const std::runtime_error& e) {
    std::printf("  checksum   FAILED\n");
    std::fflush(stdout);
    spdlog::error("{}", e.what());
    return 1;
  }
  std::printf("  checksum   ok (payload xxh64 %016" PRIx64 ", zstd frame xxh64 %016" PRIx64 "; decoded)\n",
              info.payload_xxh64, info.compressed_xxh64);
  return 0;
}

// ---- slice ---------------------------------------------------------------------------------------

// Inverse of the sRGB encoding, so that the PNG's 8-bit values are linear
// in the log tone map.
double SrgbToLinear(double v) { return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4); }

int RunSlice(const TablesArgs& a) {
  RequireFile(a.file);
  const std::string ext = Lower(fs::path(a.image).extension().string());
  if (ext != ".png" && ext != ".exr")
    throw std::invalid_argument("-o: expected an .exr or .png file name, got \"" + a.image + "\"");
  const int width = a.size[0], height = a.size[1];
  constexpr int kMaxSize = 1 << 14;
  if (width < 1 || height < 1 || width > kMaxSize || height > kMaxSize)
    throw std::invalid_argument("--size: expected W H in [1, " + std::to_string(kMaxSize) + "]");
  if (!(a.cos_theta >= -1 && a.cos_theta <= 1))
    throw std::invalid_argument("--cos: expected a value in [-1, 1], got " + std::to_string(a.cos_theta));
  if (!std::isfinite(a.phi)) throw std::invalid_argument("--phi: expected a finite angle in radians");
  if (!(a.decades > 0 && a.decades < 100))
    throw std::invalid_argument("--decades: expected a value in (0, 100)");

  TableFileInfo info;
  const MsTable table = ReadTableFile(a.file, &info);
  const double extent = info.definition.grid.extent;
  const bool rho_given = a.slice->count("--rho-max") > 0;
  if (rho_given && !(a.rho_max > 0 && std::isfinite(a.rho_max)))
    throw std::invalid_argument("--rho-max: expected a positive distance, got " + std::to_string(a.rho_max));
  const double rho_max = rho_given ? a.rho_max : extent;
  const double z0 = a.z_range.empty() ? -extent : a.z_range[0];
  const double z1 = a.z_range.empty() ? extent : a.z_range[1];
  if (!(z0 < z1 && std::isfinite(z0) && std::isfinite(z1)))
    throw std::invalid_argument("--z-range: expected Z0 < Z1, got " + std::to_string(z0) + " " +
                                std::to_string(z1));
  // phi -> -phi is a symmetry of the table: fold into [0, pi].
  const double phi = std::abs(std::remainder(a.phi, 2 * kPi));

  // Pixel centres; rho grows to the right, z to the top.
  std::vector<double> s(size_t(width) * size_t(height));
  double s_max = 0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const double rho = rho_max * (x + 0.5) / width;
      const double z = z1 - (z1 - z0) * (y + 0.5) / height;
      const double v = table.Evaluate(rho, z, a.cos_theta, phi);
      s[size_t(y) * size_t(width) + size_t(x)] = v;
      if (std::isfinite(v)) s_max = std::max(s_max, v);
    }

  ImageLayer layer{"color", width, height, std::vector<float>(3 * s.size())};
  const double top = std::log10(s_max > 0 ? s_max : 1.0);
  for (size_t i = 0; i < s.size(); ++i) {
    double v = s[i];
    if (ext == ".png" && std::isfinite(v))
      v = v > 0 ? SrgbToLinear(std::clamp((std::log10(v) - top) / a.decades + 1.0, 0.0, 1.0)) : 0.0;
    for (int c = 0; c < 3; ++c) layer.rgb[3 * i + size_t(c)] = float(v);
  }
  char slice[256];
  std::snprintf(slice, sizeof slice, "cos_theta %.9g, phi %.9g, rho 0..%.9g, z %.9g..%.9g", a.cos_theta, phi,
                rho_max, z0, z1);
  if (ext == ".exr") {
    ImageFile image;
    image.layers.push_back(std::move(layer));
    image.attributes["haze.table"] = a.file;
    image.attributes["haze.table_key"] = DefinitionKey(info.definition, info.tolerance);
    image.attributes["haze.slice"] = slice;
    WriteExr(a.image, image);
  } else {
    WritePngPreview(a.image, layer);
  }
  std::printf("wrote %s: %dx%d, %s (rho = 0 at the left, z = %.9g at the top); max S %.6g", a.image.c_str(),
              width, height, slice, z1, s_max);
  if (ext == ".png") std::printf(", PNG log tone map over %.3g decades", a.decades);
  std::printf("\n");
  return 0;
}

}  // namespace

void AddTablesCommand(CLI::App& app, TablesArgs& a) {
  a.group = app.add_subcommand("tables", "multiple-scattering tables: build, info, slice");
  a.group->require_subcommand(1);

  const TableGrid grid;
  a.build = a.group->add_subcommand("build", "build a material's point and/or segment table (orders >= m)");
  a.build->add_option("--albedo", a.albedo, "single-scattering albedo, in (0, 1)")->required();
  a.build->add_option("--g", a.g, "Henyey-Greenstein asymmetry, |g| < 1")->required();
  a.build->add_option("--order,-m", a.order, "handover order m: the table holds orders >= m")
      ->capture_default_str();
  a.build->add_option("--source", a.source, "point, segment or both")->capture_default_str();
  a.build->add_option("--extent", a.extent, "reach in mean free paths (rho <= extent, |z| <= extent)")
      ->capture_default_str();
  a.build->add_option("--photons", a.photons, "photons traced")->capture_default_str();
  a.build->add_option("--seed", a.seed, "random seed")->capture_default_str();
  a.build->add_option("--tolerance", a.tolerance, "codec: RMS error per cell relative to its RMS value")
      ->capture_default_str();
  a.build->add_option("--threads,-t", a.threads, "worker threads (0: all cores)")->capture_default_str();
  a.build
      ->add_option("--grid", a.grid,
                   "resolution n_rho n_z n_cos n_phi (default " + std::to_string(grid.n_rho) + " " +
                       std::to_string(grid.n_z) + " " + std::to_string(grid.n_cos) + " " +
                       std::to_string(grid.n_phi) + ")")
      ->expected(4);
  a.build->add_option("-o,--output", a.output,
                      "table file (.hzt); with --source both, FILE gets .point/.segment before its extension "
                      "(t.hzt: t.point.hzt and t.segment.hzt). Without -o the tables go to the cache: "
                      "$HAZE_CACHE_DIR, else $XDG_CACHE_HOME/haze/tables, else ~/.cache/haze/tables");

  a.build
      ->add_option("--sweep", a.sweep,
                   "also report size against error: encode the built table at each of these tolerances "
                   "(e.g. 0.002 0.005 0.01 0.02 0.05; needs -o)")
      ->expected(1, 64);

  a.info = a.group->add_subcommand("info", "describe a table file and verify its payload");
  a.info->add_option("file", a.file, "table file (.hzt)")->required();

  a.slice = a.group->add_subcommand("slice", "image a table over (rho, z) for one direction w_o");
  a.slice->add_option("file", a.file, "table file (.hzt)")->required();
  a.slice->add_option("--cos", a.cos_theta, "cos theta of w_o from the source axis +z")
      ->capture_default_str();
  a.slice
      ->add_option("--phi", a.phi, "azimuth of w_o from the radial direction, radians (folded into [0, pi])")
      ->capture_default_str();
  a.slice->add_option("--size", a.size, "image width and height")->expected(2)->capture_default_str();
  a.slice->add_option("--rho-max", a.rho_max, "rho at the right edge (default: the extent; left edge 0)");
  a.slice->add_option("--z-range", a.z_range, "z at the bottom and the top edge (default: -extent extent)")
      ->expected(2);
  a.slice->add_option("--decades", a.decades, "PNG: decades of the log tone map")->capture_default_str();
  a.slice
      ->add_option("-o,--output", a.image,
                   "OUT.exr: S in optical units, float, R = G = B; OUT.png: log-scaled tone map, "
                   "log10 S from max - decades (black; also S <= 0) to the max (white)")
      ->required();
}

int RunTablesCommand(const TablesArgs& a, bool quiet) {
  try {
    if (*a.build) return RunBuild(a, quiet);
    if (*a.info) return RunInfo(a);
    if (*a.slice) return RunSlice(a);
  } catch (const std::invalid_argument& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}

}  // namespace haze
