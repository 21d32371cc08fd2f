#include "sampling/csv.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>

#include "models/error.hpp"

namespace asnde {
namespace {

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t' || s[a] == '\r')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t' || s[b - 1] == '\r')) --b;
  std::string t = s.substr(a, b - a);
  if (t.size() >= 2 && t.front() == '"' && t.back() == '"') t = t.substr(1, t.size() - 2);
  return t;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return cells;
}

bool skip(const std::string& line) {
  const std::string t = trim(line);
  return t.empty() || t[0] == '#';
}

}  // namespace

std::vector<std::string> point_column_names(int n, int m) {
  std::vector<std::string> names;
  for (int i = 1; i <= n; ++i) names.push_back("x" + std::to_string(i));
  for (int j = 1; j <= m; ++j) names.push_back("u" + std::to_string(j));
  for (int j = 1; j <= m; ++j) names.push_back("udot" + std::to_string(j));
  return names;
}

PointTable read_points_csv(const std::string& file, int n, int m) {
  std::ifstream in(file);
  if (!in) throw InputError(file, "", "cannot open the CSV file for reading", "check the path and the permissions");
  std::string line;
  long lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!skip(line)) break;
  }
  if (lineno == 0 || skip(line))
    throw InputError(file, "", "the file is empty; expected a header row naming x1..xn, u1..um[, udot1..udotm]");
  {
    // Lines ended by CR alone (classic Mac OS) read as one line.
    const std::size_t cr = line.find('\r');
    if (cr != std::string::npos && cr + 1 < line.size())
      throw InputError(file, "line " + std::to_string(lineno),
                       "the lines end in a carriage return alone (CR), so the file reads as one line",
                       "convert the line endings to LF (or CRLF), e.g. with tr '\\r' '\\n'");
  }
  const std::vector<std::string> header = split(line);
  std::map<std::string, std::size_t> where;
  for (std::size_t c = 0; c < header.size(); ++c) {
    if (where.count(header[c]))
      throw InputError(file, "line " + std::to_string(lineno), "the column \"" + header[c] + "\" appears twice");
    where[header[c]] = c;
  }
  const std::vector<std::string> names = point_column_names(n, m);
  std::vector<long> col(names.size(), -1);
  int udot_found = 0;
  for (std::size_t k = 0; k < names.size(); ++k) {
    auto it = where.find(names[k]);
    if (it != where.end()) {
      col[k] = static_cast<long>(it->second);
      if (k >= static_cast<std::size_t>(n + m)) ++udot_found;
    } else if (k < static_cast<std::size_t>(n + m)) {
      throw InputError(file, "line " + std::to_string(lineno) + " (header)",
                       "missing the column \"" + names[k] + "\"",
                       "the header names x1..x" + std::to_string(n) +
                           (m > 0 ? ", u1..u" + std::to_string(m) + " and optionally udot1..udot" + std::to_string(m)
                                  : std::string()));
    }
  }
  if (udot_found != 0 && udot_found != m)
    throw InputError(file, "line " + std::to_string(lineno) + " (header)",
                     "found " + std::to_string(udot_found) + " of the " + std::to_string(m) + " udot columns",
                     "give all of udot1..udot" + std::to_string(m) + ", or none (then udot is taken as 0)");
  for (std::size_t c = 0; c < header.size(); ++c) {
    bool used = false;
    for (long k : col) used = used || k == static_cast<long>(c);
    if (!used) std::cerr << "warning: " << file << ": column \"" << header[c] << "\" is not a point column; ignored\n";
  }

  std::vector<double> values;
  std::size_t rows = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (skip(line)) continue;
    const std::vector<std::string> cells = split(line);
    if (cells.size() != header.size())
      throw InputError(file, "line " + std::to_string(lineno),
                       "expected " + std::to_string(header.size()) + " fields as in the header, found " +
                           std::to_string(cells.size()));
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (col[k] < 0) {
        values.push_back(0.0);
        continue;
      }
      const std::string& cell = cells[static_cast<std::size_t>(col[k])];
      const char* begin = cell.c_str();
      char* end = nullptr;
      const double v = std::strtod(begin, &end);
      if (cell.empty() || end != begin + cell.size() || !std::isfinite(v))
        throw InputError(file,
                         "line " + std::to_string(lineno) + ", column " + std::to_string(col[k] + 1) + " (" +
                             names[k] + ")",
                         "expected a finite number, found \"" + cell + "\"");
      values.push_back(v);
    }
    ++rows;
  }
  if (rows == 0)
    throw InputError(file, "", "the file has a header but no data rows", "add the observed points, one per line");
  PointTable t;
  t.has_udot = udot_found == m && m > 0;
  t.z = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      values.data(), static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(names.size()));
  return t;
}

}  // namespace asnde
