#include "lapnav/appliance/label_table.hpp"

#include <set>

#include "lapnav/appliance/yaml_fields.hpp"

namespace lapnav::appliance {

namespace {

core::Status read_label(const std::string& path, const YAML::Node& entry, const std::string& field,
                        std::set<int>& values, std::set<std::string>& names, core::Label& label) {
  if (!entry.IsMap()) return config_error(path, entry.Mark(), field, "expected {value, name, colour, opacity}");
  LAPNAV_TRY(check_keys(path, entry, field, {"value", "name", "colour", "opacity"}));
  for (const char* key : {"value", "name", "colour"})
    if (!entry[key]) return config_error(path, entry.Mark(), field + "." + key, "missing");
  int value = 0;
  std::vector<int> colour;
  LAPNAV_TRY(read(path, entry, field, "value", value, "a whole number"));
  LAPNAV_TRY(read(path, entry, field, "name", label.name, "a name"));
  LAPNAV_TRY(read(path, entry, field, "colour", colour, "[red, green, blue], each 0 to 255"));
  LAPNAV_TRY(read(path, entry, field, "opacity", label.opacity, "a number from 0 to 1"));
  if (value < 1 || value > 65535)
    return config_error(path, entry["value"].Mark(), field + ".value", "expected 1 to 65535 (0 is the background)");
  if (!values.insert(value).second)
    return config_error(path, entry["value"].Mark(), field + ".value",
                        "the value " + std::to_string(value) + " is listed twice");
  if (label.name.empty() || !names.insert(label.name).second)
    return config_error(path, entry["name"].Mark(), field + ".name", "expected a name not used by another label");
  const auto byte = [](int c) { return c >= 0 && c <= 255; };
  if (colour.size() != 3 || !byte(colour[0]) || !byte(colour[1]) || !byte(colour[2]))
    return config_error(path, entry["colour"].Mark(), field + ".colour", "expected [red, green, blue], each 0 to 255");
  if (!(label.opacity >= 0 && label.opacity <= 1))
    return config_error(path, entry["opacity"].Mark(), field + ".opacity", "expected a number from 0 to 1");
  label.value = static_cast<std::uint16_t>(value);
  for (std::size_t c = 0; c < 3; ++c) label.colour[c] = static_cast<std::uint8_t>(colour[c]);
  return {};
}

}  // namespace

core::Result<core::LabelTable> read_label_table(const std::string& path) {
  auto loaded = load_yaml(path, "labels");
  if (!loaded) return loaded.error();
  const YAML::Node root = loaded.value();
  const YAML::Node list = root["labels"];
  if (!list || !list.IsSequence() || list.size() == 0)
    return config_error(path, root.Mark(), "labels", "expected a non-empty 'labels:' list");
  core::LabelTable table;
  std::set<int> values;
  std::set<std::string> names;
  for (std::size_t i = 0; i < list.size(); ++i) {
    core::Label label;
    if (auto s = read_label(path, list[i], "labels[" + std::to_string(i) + "]", values, names, label); !s)
      return s.error();
    table.labels.push_back(label);
  }
  return table;
}

}  // namespace lapnav::appliance
