#pragma once
// result.yaml's `link_parameters` (`--model full`, contact and PSD data alike):
// every joint origin's error, {name, joint, unit, value, sigma, held,
// identifiable, identifiability}, sigma null where held.
#include <vector>

#include <yaml-cpp/yaml.h>

#include "pointcal/datasets/yaml_scalars.hpp"
#include "pointcal/solver/link_errors.hpp"

namespace pointcal::app {

inline YAML::Node link_parameters_node(const std::vector<solver::LinkParameter>& parameters) {
  YAML::Node list(YAML::NodeType::Sequence);
  for (const solver::LinkParameter& p : parameters) {
    YAML::Node entry;
    entry["name"] = p.name;
    entry["joint"] = p.joint + 1;
    entry["unit"] = p.component < 3 ? "mm" : "rad";
    entry["value"] = datasets::yaml_double_node(p.value);
    entry["sigma"] = p.sigma ? datasets::yaml_double_node(*p.sigma) : YAML::Node(YAML::NodeType::Null);
    entry["held"] = p.held;
    entry["identifiable"] = p.identifiable;
    entry["identifiability"] = datasets::yaml_string_node(p.identifiability);
    list.push_back(entry);
  }
  return list;
}

}  // namespace pointcal::app
