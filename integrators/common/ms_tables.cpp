#include "integrators/common/ms_tables.h"

#include <stdexcept>

#include "mstables/table_set.h"

namespace haze {

std::vector<MsMediumTables> CollectMsTables(const Scene& scene, const TableSet& tables, int m,
                                            MsBoundary boundary, SourceType source,
                                            const std::string& method) {
  const char* kind = source == SourceType::kPoint ? "point" : "segment";
  std::vector<MsMediumTables> out(scene.media.size());
  for (size_t i = 0; i < scene.media.size(); ++i) {
    const Medium& medium = scene.media[i];
    MsMediumTables& t = out[i];
    t.sigma_t = medium.sigma_t;
    const MediumTables& set = tables.ForMedium(int(i));
    for (int c = 0; c < 3; ++c) {
      const MsTable* table = (source == SourceType::kPoint ? set.point : set.segment)[size_t(c)].get();
      if (table && (table->definition().source != source || table->definition().min_order != m))
        throw std::invalid_argument(method + ": the table of medium \"" + medium.name + "\" channel " +
                                    std::to_string(c) + " is not a " + kind + " table of order " +
                                    std::to_string(m));
      if (!table && medium.sigma_s[c] > 0)
        throw std::invalid_argument(method + ": no " + kind + " table for medium \"" + medium.name +
                                    "\" channel " + std::to_string(c));
      t.table[size_t(c)] = table;
    }
    t.shared = t.table[0] == t.table[1] && t.table[0] == t.table[2] && medium.sigma_t.IsGray();
    if (t.any())
      t.boundary = MakeBoundaryContext(scene, int(i),
                                       int(i) == scene.camera_medium ? MsBoundary::kNone : boundary, &tables);
  }
  return out;
}

bool TablePartOn(const RenderSettings& settings, int m, const std::string& method) {
  if (!settings.tables) throw std::invalid_argument(method + " needs the multiple-scattering tables");
  if (!settings.layout.has_ms_layer())
    throw std::invalid_argument(method + " needs a film layout with the ms layer");
  const bool covers = settings.min_order <= m && settings.max_order < 0;
  const bool below = settings.max_order >= 0 && settings.max_order < m;
  if (!covers && !below)
    throw std::invalid_argument(method + ": the order range must contain all orders >= ms_order (" +
                                std::to_string(m) + ") or none of them");
  return covers;
}

}  // namespace haze
