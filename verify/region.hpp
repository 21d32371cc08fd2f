#pragma once
// Regions for the verifier beyond the domain box.
//
// The data's tube: the cells of a K-per-axis grid over the (x, u) part of the
// domain box that contain an observed point, dilated by D cells (every cell within
// D steps along each axis of a marked one), each with the full udot range of the
// domain. Observed points outside the domain box are not in any cell (counted).
#include <map>
#include <string>
#include <vector>

#include "sampling/csv.hpp"
#include "verify/branch_and_bound.hpp"

namespace asnde {

struct TubeStats {
  std::size_t points = 0, outside = 0, marked_cells = 0, cells = 0;
};

/// The tube of the observed points (rows of data.z; only the x, u columns are read).
Region tube_region(const Model& model, const PointTable& data, int cells_per_axis, int dilate, TubeStats* stats = nullptr);

/// The tube of the points in a CSV file (sampling/csv.hpp), with `data_file` set;
/// an InputError naming the file when no point lies in the domain box.
Region tube_region_from_csv(const Model& model, const std::string& csv, int cells_per_axis, int dilate,
                            TubeStats* stats = nullptr);

/// Finds the cell of a region that holds a box. The cells must lie on a product
/// grid (each cell's lower corner is a grid point, as in the box and tube
/// regions): the candidate is the cell at the largest grid point at or below the
/// box's lower corner, checked exactly. Keeps a reference to the region.
class RegionIndex {
 public:
  explicit RegionIndex(const Region& region);
  /// The index of a cell that holds [lo, hi], or -1 if none does.
  long cell_holding(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) const;

 private:
  const Region& region_;
  std::vector<std::vector<double>> grid_;  // per axis, the cells' lower ends, sorted
  std::map<std::vector<double>, long> cell_of_;
};

}  // namespace asnde
