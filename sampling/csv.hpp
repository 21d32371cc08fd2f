#pragma once
// Points from a CSV file with a header row naming the columns x1..xn, u1..um and,
// optionally, udot1..udotm (all or none). Other columns are ignored (a warning
// names them). Blank lines and lines starting with '#' are skipped. Every cell of
// a used column must be a finite number; errors name the file, line and column.
#include <Eigen/Dense>

#include <string>
#include <vector>

namespace asnde {

struct PointTable {
  Eigen::MatrixXd z;      ///< rows x (n + 2m): x, u, udot (udot zero when not recorded)
  bool has_udot = false;  ///< whether the file had udot columns
};

PointTable read_points_csv(const std::string& file, int n, int m);

/// Column names of a point z = (x, u, udot): x1..xn, u1..um, udot1..udotm.
std::vector<std::string> point_column_names(int n, int m);

}  // namespace asnde
