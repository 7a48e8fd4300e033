#include "lapnav/io/fiducial_file.hpp"

#include <cstdio>
#include <fstream>
#include <set>

#include "lapnav/io/csv_reader.hpp"

namespace lapnav::io {

core::Result<std::vector<core::registration::Fiducial>> read_fiducials(const std::string& path) {
  auto opened = CsvReader::open(path, {"name", "x_mm", "y_mm", "z_mm"});
  if (!opened) return opened.error();
  CsvReader& row = opened.value();
  std::vector<core::registration::Fiducial> out;
  std::set<std::string> names;
  auto read = row.each_row([&]() -> core::Status {
    core::registration::Fiducial f{std::string(row.field(0)), {}};
    for (int k = 0; k < 3; ++k) {
      auto v = row.number(k + 1);
      if (!v) return v.error();
      f.position_mm(k) = v.value();
    }
    if (!f.name.empty() && !names.insert(f.name).second) return row.error(0, "'" + f.name + "' appears twice");
    out.push_back(f);
    return {};
  });
  if (!read) return read.error();
  if (out.empty()) return core::invalid(path + ": holds no points");
  return out;
}

core::Status write_fiducials(const std::string& path, const std::vector<core::registration::Fiducial>& points) {
  std::ofstream out(path);
  out << "name,x_mm,y_mm,z_mm\n";
  char row[160];
  for (const auto& p : points) {
    std::snprintf(row, sizeof row, ",%.4f,%.4f,%.4f\n", p.position_mm.x(), p.position_mm.y(), p.position_mm.z());
    out << p.name << row;
  }
  if (!out) return core::invalid("cannot write " + path);
  return {};
}

}  // namespace lapnav::io
