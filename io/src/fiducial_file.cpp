#include "lapnav/io/fiducial_file.hpp"

#include <cstdio>
#include <fstream>
#include <set>

#include "lapnav/io/csv_reader.hpp"

namespace lapnav::io {

core::Result<std::vector<core::registration::Fiducial>> read_fiducials(const std::string& path) {
  std::set<std::string> names;
  auto points = read_csv_rows<core::registration::Fiducial>(
      path, {"name", "x_mm", "y_mm", "z_mm"},
      [&names](const CsvReader& row) -> core::Result<core::registration::Fiducial> {
        core::registration::Fiducial f{std::string(row.field(0)), {}};
        for (int k = 0; k < 3; ++k) {
          auto v = row.number(k + 1);
          if (!v) return v.error();
          f.position_mm(k) = v.value();
        }
        if (!f.name.empty() && !names.insert(f.name).second) return row.error(0, "'" + f.name + "' appears twice");
        return f;
      });
  if (points && points.value().empty()) return core::invalid(path + ": holds no points");
  return points;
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
