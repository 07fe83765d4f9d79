// The multiple-scattering tables of every medium of a scene as the table
// methods (vrl_ms, upbp_ms) read them: per channel, the table of one source
// type at the handover order m, the extinction it is scaled by, and the
// medium's boundary context for the lookups (ms_boundary.h).
#pragma once

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "engine/core/rgb.h"
#include "engine/scene/scene.h"
#include "integrators/common/ms_boundary.h"
#include "integrators/integrator.h"
#include "mstables/ms_table.h"

namespace haze {

class TableSet;

/// One medium's tables, per channel (null: the channel does not scatter),
/// and its extinction. `shared`: one table and one sigma_t serve all
/// channels (gray media), so a lookup is done once.
struct MsMediumTables {
  std::array<const MsTable*, 3> table{};
  RGB sigma_t;
  bool shared = false;
  MsBoundaryContext boundary;  // ms_boundary (none for the camera's medium: unbounded)
  bool any() const { return table[0] || table[1] || table[2]; }
};

/// The `source` tables of every medium of `scene` from `tables` (built for
/// handover order m) with boundary handling `boundary`; throws
/// std::invalid_argument, naming `method`, if a scattering channel has no
/// such table of order m.
std::vector<MsMediumTables> CollectMsTables(const Scene& scene, const TableSet& tables, int m,
                                            MsBoundary boundary, SourceType source,
                                            const std::string& method);

/// A table method's preconditions for handover order m (throws
/// std::invalid_argument naming `method`): the job has tables and the ms
/// layer, and its order range holds all orders >= m or none of them (the
/// table mixes them: it is on or off as a whole). Returns whether it is on.
bool TablePartOn(const RenderSettings& settings, int m, const std::string& method);

/// Per channel c with a table: lookup(table, sigma_t[c], c) * exp(-sigma_t[c]
/// t), the source term at camera distance t attenuated back to the ray's
/// start; one lookup for all channels of a shared (gray) medium.
template <typename Lookup>
RGB AttenuatedLookups(const MsMediumTables& tables, double t, Lookup&& lookup) {
  if (tables.shared) {
    const double sigma = tables.sigma_t[0];
    return RGB(lookup(*tables.table[0], sigma, 0) * std::exp(-sigma * t));
  }
  RGB s;
  for (int c = 0; c < 3; ++c) {
    const MsTable* table = tables.table[size_t(c)];
    const double sigma = tables.sigma_t[c];
    s[c] = table ? lookup(*table, sigma, c) * std::exp(-sigma * t) : 0.0;
  }
  return s;
}

}  // namespace haze
