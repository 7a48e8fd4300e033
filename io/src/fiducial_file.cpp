#include "lapnav/io/fiducial_file.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

namespace lapnav::io {

core::Result<std::vector<core::registration::Fiducial>> read_fiducials(const std::string& path) {
  const auto refuse = [&](int line, const std::string& what) {
    std::string where = path;
    if (line > 0) where.append(":").append(std::to_string(line));
    return core::Error{core::ErrorKind::invalid_argument, where + ": " + what};
  };
  std::ifstream in(path);
  if (!in) return refuse(0, "cannot be read");
  std::string line;
  int n = 0;
  const auto next = [&] {
    while (std::getline(in, line)) {
      ++n;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (!line.empty() && line[0] != '#') return true;
    }
    return false;
  };
  if (!next() || line != "name,x_mm,y_mm,z_mm") return refuse(n, "expected the header name,x_mm,y_mm,z_mm");
  std::vector<core::registration::Fiducial> out;
  std::set<std::string> names;
  while (next()) {
    std::stringstream row(line);
    std::string fields[5];
    int count = 0;
    while (count < 5 && std::getline(row, fields[count], ',')) ++count;
    if (count != 4) return refuse(n, "expected name,x_mm,y_mm,z_mm");
    core::registration::Fiducial f{fields[0], {}};
    for (int k = 0; k < 3; ++k) {
      char* end = nullptr;
      f.position_mm(k) = std::strtod(fields[k + 1].c_str(), &end);
      if (fields[k + 1].empty() || *end != '\0') return refuse(n, "'" + fields[k + 1] + "' is not a number");
    }
    if (!f.position_mm.allFinite()) return refuse(n, "the position is not finite");
    if (!f.name.empty() && !names.insert(f.name).second) return refuse(n, f.name + " appears twice");
    out.push_back(f);
  }
  if (out.empty()) return refuse(0, "holds no points");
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
  if (!out) return core::Error{core::ErrorKind::invalid_argument, "cannot write " + path};
  return {};
}

}  // namespace lapnav::io
