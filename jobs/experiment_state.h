// What `haze run`, its shards (`--shard i/N`) and `haze merge` share: the
// scene points of an expanded manifest with their references, the identity
// of every job, measurement against the reference, and results.json (plus
// the report) written from the jobs' sidecars (docs/experiments.md).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/film/film.h"
#include "engine/film/image_io.h"
#include "jobs/manifest.h"

namespace haze {

/// One reference per (scene, scene-sweep point): the jobs that share it.
struct ScenePoint {
  const ExperimentJob* job = nullptr;  // the first job of the point (its scene document)
  uint64_t scene_hash = 0;
  std::vector<uint8_t> mask;
  std::string ref_key;
  ImageFile reference;
  double ref_rel_variance = 0;  // the reference's own noise in relMSE units, under the manifest's mask
  nlohmann::json entry;
};

class ExperimentState {
 public:
  /// Parses every scene point (hash, mask, reference key); renders nothing.
  ExperimentState(const Manifest& manifest, std::vector<ExperimentJob> jobs, std::filesystem::path dir);

  const Manifest& manifest() const { return m_; }
  const std::vector<ExperimentJob>& jobs() const { return jobs_; }
  const std::filesystem::path& dir() const { return dir_; }
  const ScenePoint& PointOf(size_t job) const;

  /// Hash of everything that decides job i's result (a finished job with the
  /// same hash is kept by --resume and merged by `haze merge`).
  const std::string& JobHash(size_t job) const { return hashes_[job]; }
  /// The handover order of a table method (0 for others).
  int MsOrder(size_t job) const;

  /// Prints the jobs, the references and the total budget (`--dry-run`).
  void PrintPlan(const std::string& reference_dir) const;

  /// Renders or loads every point's reference and copies it into
  /// DIR/references. False when `cancel` interrupted it.
  bool LoadReferences(const std::string& reference_dir, int threads, bool progress,
                      const std::atomic<bool>* cancel);

  /// Checkpoint record of job i's film: times, passes and metrics against the
  /// reference (LoadReferences first).
  nlohmann::json Measure(size_t job, const Film& film, double seconds, double cpu_seconds) const;

  /// results.json: starts the document (keeps started_at of an earlier run
  /// when resuming), records a job's status and sidecar, writes it (and the
  /// report: at most every 10 s unless `final`).
  void BeginResults(bool resume);
  void SetJob(size_t job, const std::string& status, const nlohmann::json& sidecar);
  bool JobDone(size_t job) const { return entries_[job]["status"] == "done"; }
  void WriteResults(bool final);
  /// Sets a top-level field of results.json (after BeginResults).
  void Annotate(const std::string& key, nlohmann::json value) { results_[key] = std::move(value); }

 private:
  nlohmann::json Entry(size_t job, const std::string& status, const nlohmann::json& sidecar) const;
  nlohmann::json GroupEntries();

  const Manifest& m_;
  std::vector<ExperimentJob> jobs_;
  std::filesystem::path dir_;
  std::map<std::string, ScenePoint> points_;
  std::vector<std::string> point_order_;
  std::vector<std::string> hashes_;
  nlohmann::json results_;
  std::vector<nlohmann::json> entries_;
  std::map<std::string, nlohmann::json> group_cache_;
  std::chrono::steady_clock::time_point last_report_;
};

/// The sidecar of a job directory (or null when missing or unreadable).
nlohmann::json ReadJsonOrNull(const std::filesystem::path& path);

/// UTC time as 2026-12-15T04:00:00Z; and the machine, for records.
std::string UtcNow();
nlohmann::json MachineJson();

}  // namespace haze
