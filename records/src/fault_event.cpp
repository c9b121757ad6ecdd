#include "pointcal/records/fault_event.hpp"

namespace pointcal::records {

std::map<std::string, int> count_faults(const std::vector<FaultEvent>& faults) {
  std::map<std::string, int> counts;
  for (const auto& f : faults) ++counts[f.kind];
  return counts;
}

}  // namespace pointcal::records
