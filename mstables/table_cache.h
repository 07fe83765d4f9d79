// An on-disk cache of multiple-scattering tables, keyed by everything that
// defines them (DefinitionKey): <dir>/<key>.hzt, and of the half-space gains
// traced with them: <dir>/gain-<key>.json. Entries are written
// atomically, so concurrent builders of one key at worst both build it; a
// missing, corrupt, truncated or mismatched entry is rebuilt and replaced,
// with a warning naming the file and the reason.
#pragma once

#include <string>

#include "mstables/halfspace_gain.h"
#include "mstables/ms_table.h"
#include "mstables/table_builder.h"

namespace haze {

class TableCache {
 public:
  explicit TableCache(std::string dir);

  const std::string& dir() const { return dir_; }
  std::string PathFor(const TableDefinition& def, double tolerance) const;

  /// The cached table, or a new one built, encoded with `tolerance` and
  /// written. Either way the table is the one decoded from the file's
  /// payload, so a cache hit and a fresh build give identical values.
  /// `built`, if given, says which happened; `progress` reports the build.
  MsTable GetOrBuild(const TableDefinition& def, double tolerance, bool* built = nullptr,
                     const TableProgress& progress = {});

  /// The cached half-space gain (<dir>/gain-<key>.json, gain_file.h), or a
  /// new one traced and written; a damaged entry is traced again and
  /// replaced, with a warning.
  HalfspaceGain GetOrBuildGain(const HalfspaceGainDefinition& def, bool* built = nullptr);
  std::string GainPathFor(const HalfspaceGainDefinition& def) const;

 private:
  std::string dir_;
};

/// The cache directory of the command line: $HAZE_CACHE_DIR, else
/// $XDG_CACHE_HOME/haze/tables, else ~/.cache/haze/tables. Created if
/// missing; throws std::runtime_error if it cannot be.
std::string DefaultTableCacheDir();

}  // namespace haze
