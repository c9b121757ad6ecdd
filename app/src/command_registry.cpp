#include "pointcal/app/command_registry.hpp"

namespace pointcal::app {

std::vector<CommandEntry>& command_registry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

}  // namespace pointcal::app
