// The multiple-scattering tables one job needs (the pipeline's `tables`
// stage, run once before the first pass and timed apart from rendering).
// For every scattering medium of the scene and every colour channel: the
// point and segment tables (those the integrator reads: TableOptions) of
// that channel's (albedo, g) at the job's handover order m, reaching as far
// as light can travel inside the medium
// (PHYSICS.md, "Extent and resolution follow the scene"): the largest chord
// of the medium's shapes, in that channel's mean free paths, rounded up to a
// coarse ladder so that nearby scenes share cache entries. Channels (and
// media) with equal definitions share one table; gray media need one.
#pragma once

#include <array>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "engine/scene/scene.h"
#include "mstables/halfspace_gain.h"
#include "mstables/table_cache.h"

namespace haze {

struct TableOptions {
  int min_order = 3;  // m: the tables carry orders >= m
  int64_t photons = int64_t(1) << 20;
  uint64_t seed = 1;
  double tolerance = 0.01;  // codec error per cell, relative
  TableGrid grid;           // resolution; the extent is set per medium and channel
  // ms_boundary = halfspace: the half-space gains of each medium's boundary
  // IORs (halfspace_gain.h), traced with as many photons as a table.
  bool halfspace_gains = false;
  // ... tallying light reflected at the boundary before the camera-side
  // event too (HalfspaceGainDefinition::reflected).
  bool gains_reflected = false;
  // Which sources the job's integrator looks up (vrl_ms: segment tables only).
  bool point_tables = true, segment_tables = true;
};

struct MediumTables {
  // Per channel; null where the channel does not scatter.
  std::array<std::shared_ptr<const MsTable>, 3> point, segment;
  // Per distinct IOR of the medium's boundaries (halfspace_gains):
  // that IOR and its per-channel gains (null where the channel does not scatter).
  std::vector<std::pair<double, std::array<std::shared_ptr<const HalfspaceGain>, 3>>> gains;
  /// The gain of boundary IOR eta for channel c; null if there is none.
  const HalfspaceGain* Gain(double eta, int c) const {
    for (const auto& [ior, per_channel] : gains)
      if (ior == eta) return per_channel[size_t(c)].get();
    return nullptr;
  }
};

/// One distinct table of a TableSet, as the job's sidecar reports it.
struct TableRecord {
  TableDefinition definition;
  bool built = false;  // false: loaded from the cache
  double seconds = 0;  // building (or loading) it
  std::string path;    // its cache file
  int64_t file_bytes = 0;
  double codec_error = 0;        // RMS, relative, against the uncompressed table
  double statistical_error = 0;  // RMS standard error / RMS value
};

/// One half-space gain of a TableSet.
struct GainRecord {
  HalfspaceGainDefinition definition;
  bool built = false;  // false: loaded from the cache
  double seconds = 0;  // tracing it (when it was traced, if loaded)
  double relative_error = 0;
};

class TableSet {
 public:
  /// Throws std::invalid_argument for a scattering medium without absorption
  /// in some channel (albedo 1: an infinite medium's field has no finite
  /// table).
  TableSet(const Scene& scene, const TableOptions& options, TableCache& cache,
           const TableProgress& progress = {});

  const MediumTables& ForMedium(int medium) const { return media_[size_t(medium)]; }
  double seconds() const { return seconds_; }
  int tables_built() const { return built_; }
  int tables_loaded() const { return loaded_; }
  /// Distinct tables (after sharing).
  int num_tables() const { return built_ + loaded_; }
  /// Distinct half-space gains (traced, or loaded from the cache).
  int num_gains() const { return int(gain_records_.size()); }
  const std::vector<TableRecord>& table_records() const { return table_records_; }
  const std::vector<GainRecord>& gain_records() const { return gain_records_; }

 private:
  using GainKey = std::tuple<double, double, double, double>;  // albedo, g, eta, extent
  using GainCache = std::map<GainKey, std::shared_ptr<const HalfspaceGain>>;
  void BuildGains(const Scene& scene, int medium, const TableOptions& options, TableCache& files,
                  GainCache& cache);

  std::vector<MediumTables> media_;
  std::vector<TableRecord> table_records_;
  std::vector<GainRecord> gain_records_;
  double seconds_ = 0;
  int built_ = 0, loaded_ = 0;
};

/// The relative IOR (eta_inside / eta_outside) a shape's boundary presents
/// to the medium it holds: its dielectric material's, 1 for any other
/// (index-matched: light crosses it unchanged as far as the tables know).
double BoundaryIor(const Scene& scene, const Shape& shape);

/// The boundary IORs of the shapes that hold `medium`, ascending and
/// distinct.
std::vector<double> BoundaryIors(const Scene& scene, int medium);

/// Largest chord of the region a medium fills, in scene units: the diagonal
/// of the bounds of the shapes holding it (of the whole scene for the
/// medium around the camera). 0 if no shape holds it.
double MediumChord(const Scene& scene, int medium);

/// The table extent, in mean free paths, for a chord of `optical_chord`:
/// rounded up to 1, 1.5, 2, 3, 4, 6, 8, ... and clamped to [1, 256].
double RoundedExtent(double optical_chord);

/// The extent a medium's table gets: its optical chord, but no more than
/// 16 diffusion lengths (1 / sigma_tr, sigma_tr = sqrt(3 (1 - albedo)
/// (1 - albedo g)) in mean free paths), where the field has fallen by
/// e^-16 and more: a fixed grid spread over a longer range only loses
/// resolution near the source (on a 100-mfp slab at albedo 0.5 and g 0.7
/// the laterally integrated field came out 6.4 % high at extent 192, 3.0 %
/// at 24, when tables held cell averages; conserving node values,
/// cell_averages.h, took most of that away, but what a coarse cell cannot
/// resolve it still cannot). Rounded by RoundedExtent.
double TableExtent(double optical_chord, double albedo, double g);

}  // namespace haze
