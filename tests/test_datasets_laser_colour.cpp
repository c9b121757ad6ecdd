// The laser section's optional `colour` (docs/COLOUR.md): a wavelength in nm
// or a named colour, absent by default (red, 650 nm), written back as nm, and
// each kind of bad value rejected naming the file and key path.
#include <gtest/gtest.h>

#include <string>

#include "datasets_test_support.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/yaml_node.hpp"

namespace {

using namespace pointcal;

kinematics::LaserBeam laser_from(const std::string& colour) {
  const std::string yaml = "laser: {origin: [0, 40, 30], direction: [0, 0, 1]" +
                           (colour.empty() ? std::string() : ", colour: " + colour) + "}";
  return datasets::read_laser(datasets::YamlNode::from_string(yaml, "s.yaml")["laser"]);
}

TEST(LaserColour, AbsentMeansTheDefaultRed) {
  EXPECT_FALSE(laser_from("").wavelength_nm.has_value());
  EXPECT_EQ(kinematics::kDefaultLaserWavelengthNm, 650.0);
}

TEST(LaserColour, NamesAndWavelengths) {
  EXPECT_EQ(*laser_from("red").wavelength_nm, 650.0);
  EXPECT_EQ(*laser_from("green").wavelength_nm, 532.0);
  EXPECT_EQ(*laser_from("blue").wavelength_nm, 450.0);
  EXPECT_EQ(*laser_from("violet").wavelength_nm, 405.0);
  EXPECT_EQ(*laser_from("635").wavelength_nm, 635.0);
  EXPECT_EQ(*laser_from("520.5").wavelength_nm, 520.5);
}

TEST(LaserColour, WrittenBackAsNanometres) {
  kinematics::LaserBeam laser = laser_from("green");
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "laser" << YAML::Value;
  datasets::emit(out, laser);
  out << YAML::EndMap;
  const auto back = datasets::read_laser(datasets::YamlNode::from_string(out.c_str(), "back.yaml")["laser"]);
  ASSERT_TRUE(back.wavelength_nm.has_value());
  EXPECT_EQ(*back.wavelength_nm, 532.0);
  laser.wavelength_nm.reset();
  YAML::Emitter plain;
  datasets::emit(plain, laser);
  EXPECT_EQ(std::string(plain.c_str()).find("colour"), std::string::npos) << "absent stays absent";
}

TEST(LaserColour, BadValuesNameTheKey) {
  for (const char* bad : {"purple", "1064", "300", "-650", "[650]"})
    test::expect_file_error([&] { laser_from(bad); }, "s.yaml", "laser.colour",
                            std::string(bad) == "[650]" ? "expected a string" : "380 to 780");
}

}  // namespace
