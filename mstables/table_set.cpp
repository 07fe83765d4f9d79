#include "mstables/table_set.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <stdexcept>
#include <tuple>

#include <spdlog/spdlog.h>

#include "mstables/table_file.h"

namespace haze {

double MediumChord(const Scene& scene, int medium) {
  if (medium == scene.camera_medium) return Length(scene.bounds.Diagonal());
  Bounds3 b;
  for (const Shape& s : scene.shapes)
    if (s.interior_medium == medium) b.Extend(s.Bounds());
  return b.Empty() ? 0.0 : Length(b.Diagonal());
}

double BoundaryIor(const Scene& scene, const Shape& shape) {
  if (shape.material < 0) return 1;
  const Material& material = scene.materials[size_t(shape.material)];
  return material.type == MaterialType::kDielectric ? material.ior : 1.0;
}

std::vector<double> BoundaryIors(const Scene& scene, int medium) {
  std::vector<double> iors;
  for (const Shape& s : scene.shapes)
    if (s.interior_medium == medium) iors.push_back(BoundaryIor(scene, s));
  std::sort(iors.begin(), iors.end());
  iors.erase(std::unique(iors.begin(), iors.end()), iors.end());
  return iors;
}

double RoundedExtent(double optical_chord) {
  constexpr double kMax = 256;
  double step = 1;
  while (step < kMax) {
    if (optical_chord <= step) return step;
    if (optical_chord <= 1.5 * step) return 1.5 * step;
    step *= 2;
  }
  return kMax;
}

double TableExtent(double optical_chord, double albedo, double g) {
  constexpr double kDiffusionLengths = 16;
  const double sigma_tr = std::sqrt(3 * (1 - albedo) * (1 - albedo * g));
  return RoundedExtent(sigma_tr > 0 ? std::min(optical_chord, kDiffusionLengths / sigma_tr) : optical_chord);
}

TableSet::TableSet(const Scene& scene, const TableOptions& options, TableCache& cache,
                   const TableProgress& progress) {
  const auto start = std::chrono::steady_clock::now();
  media_.resize(scene.media.size());
  using Key = std::tuple<int, double, double, double>;  // source, albedo, g, extent
  std::map<Key, std::shared_ptr<const MsTable>> shared;
  GainCache gain_cache;
  for (size_t m = 0; m < scene.media.size(); ++m) {
    const Medium& medium = scene.media[m];
    const double chord = MediumChord(scene, int(m));
    for (int c = 0; c < 3; ++c) {
      if (!(medium.sigma_s[c] > 0)) continue;
      if (!(medium.sigma_a[c] > 0))
        throw std::invalid_argument("medium \"" + medium.name + "\" has no absorption in channel " +
                                    std::to_string(c) +
                                    ": multiple-scattering tables need albedo < 1 (an infinite non-absorbing "
                                    "medium has no finite field)");
      const double albedo = medium.sigma_s[c] / medium.sigma_t[c];
      const double extent = TableExtent(chord * medium.sigma_t[c], albedo, medium.g);
      for (SourceType source : {SourceType::kPoint, SourceType::kSegment}) {
        if (!(source == SourceType::kPoint ? options.point_tables : options.segment_tables)) continue;
        const Key key{int(source), albedo, medium.g, extent};
        auto& slot = shared[key];
        if (!slot) {
          TableDefinition def;
          def.source = source;
          def.albedo = albedo;
          def.g = medium.g;
          def.min_order = options.min_order;
          def.photons = options.photons;
          def.seed = options.seed;
          def.grid = options.grid;
          def.grid.extent = extent;
          bool built = false;
          const auto table_start = std::chrono::steady_clock::now();
          slot = std::make_shared<const MsTable>(cache.GetOrBuild(def, options.tolerance, &built, progress));
          (built ? built_ : loaded_)++;
          TableRecord record;
          record.definition = def;
          record.built = built;
          record.seconds =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - table_start).count();
          record.path = cache.PathFor(def, options.tolerance);
          try {  // the header only; the table itself is already in memory
            const TableFileInfo info = ReadTableFileInfo(record.path);
            record.file_bytes = info.file_bytes;
            record.codec_error = info.rms_relative_error;
            record.statistical_error = info.stats.relative_error;
          } catch (const std::runtime_error& e) {  // replaced or removed since: only the report loses
            spdlog::warn("cannot describe the table just loaded: {}", e.what());
          }
          table_records_.push_back(record);
          spdlog::info("{} table for medium \"{}\" channel {} (albedo {:.4g}, g {}, m {}, extent {} mfp): {}",
                       source == SourceType::kPoint ? "point" : "segment", medium.name, c, albedo, medium.g,
                       options.min_order, extent, built ? "built" : "from cache");
        }
        (source == SourceType::kPoint ? media_[m].point : media_[m].segment)[size_t(c)] = slot;
      }
    }
    if (options.halfspace_gains) BuildGains(scene, int(m), options, cache, gain_cache);
  }
  seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void TableSet::BuildGains(const Scene& scene, int medium_index, const TableOptions& options,
                          TableCache& files, GainCache& cache) {
  const Medium& medium = scene.media[size_t(medium_index)];
  MediumTables& tables = media_[size_t(medium_index)];
  for (double eta : BoundaryIors(scene, medium_index)) {
    std::array<std::shared_ptr<const HalfspaceGain>, 3> per_channel;
    for (int c = 0; c < 3; ++c) {
      // The channel's albedo and extent, from whichever table the job reads (both share them).
      const MsTable* table =
          tables.segment[size_t(c)] ? tables.segment[size_t(c)].get() : tables.point[size_t(c)].get();
      if (!table) continue;
      HalfspaceGainDefinition def;
      def.albedo = table->definition().albedo;
      def.g = medium.g;
      def.min_order = options.min_order;
      def.eta = eta;
      def.extent = table->definition().grid.extent;
      def.photons = options.photons;
      def.seed = options.seed;
      def.reflected = options.gains_reflected;
      auto& slot = cache[GainKey{def.albedo, def.g, eta, def.extent}];
      if (!slot) {
        bool built = false;
        slot = std::make_shared<const HalfspaceGain>(files.GetOrBuildGain(def, &built));
        gain_records_.push_back({def, built, slot->seconds(), slot->relative_error()});
        spdlog::info(
            "halfspace gain for medium \"{}\" channel {} (albedo {:.4g}, g {}, m {}, IOR {}): {} photons, "
            "{}, relative error {:.2g}",
            medium.name, c, def.albedo, def.g, def.min_order, eta, def.photons,
            built ? fmt::format("traced in {:.2f} s", slot->seconds()) : std::string("from cache"),
            slot->relative_error());
      }
      per_channel[size_t(c)] = slot;
    }
    tables.gains.emplace_back(eta, per_channel);
  }
}

}  // namespace haze
