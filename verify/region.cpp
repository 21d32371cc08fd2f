#include "verify/region.hpp"

#include <cmath>
#include <unordered_set>
#include <vector>

#include "models/error.hpp"
#include "sampling/csv.hpp"

namespace asnde {

Region tube_region(const Model& model, const PointTable& data, int K, int dilate, TubeStats* stats) {
  if (K < 1) throw InputError("--cells", "", "expected at least 1 cell per axis, found " + std::to_string(K));
  if (dilate < 0) throw InputError("--dilate", "", "expected a dilation >= 0 cells, found " + std::to_string(dilate));
  const int n = model.n, m = model.m, d = n + m;
  const Box dom = model.domain.joint();
  double total = std::pow(static_cast<double>(K), d);
  if (total > 4e6)
    throw InputError("--cells", "", "a grid of " + std::to_string(K) + "^" + std::to_string(d) + " cells is too large",
                     "use fewer cells per axis (at most 4 million cells in all)");
  auto index_of = [&](const std::vector<long>& c) {
    std::uint64_t id = 0;
    for (int k = d - 1; k >= 0; --k) id = id * static_cast<std::uint64_t>(K) + static_cast<std::uint64_t>(c[k]);
    return id;
  };
  TubeStats st;
  std::unordered_set<std::uint64_t> marked;
  std::vector<std::vector<long>> marked_list;
  for (Eigen::Index r = 0; r < data.z.rows(); ++r) {
    ++st.points;
    std::vector<long> c(d);
    bool inside = true;
    for (int k = 0; k < d; ++k) {
      const double v = data.z(r, k), lo = dom.lo[k], hi = dom.hi[k];
      if (!(v >= lo && v <= hi)) {
        inside = false;
        break;
      }
      const double w = hi - lo;
      long i = w > 0 ? static_cast<long>(std::floor((v - lo) / w * K)) : 0;
      c[k] = std::min<long>(std::max<long>(i, 0), K - 1);
    }
    if (!inside) {
      ++st.outside;
      continue;
    }
    if (marked.insert(index_of(c)).second) marked_list.push_back(c);
  }
  st.marked_cells = marked_list.size();
  // Dilation: every cell within `dilate` steps per axis of a marked one.
  std::unordered_set<std::uint64_t> cells;
  std::vector<std::vector<long>> cell_list;
  const long span = 2L * dilate + 1;
  long offsets = 1;
  for (int k = 0; k < d; ++k) offsets *= span;
  for (const auto& c : marked_list)
    for (long o = 0; o < offsets; ++o) {
      std::vector<long> q(c);
      long rest = o;
      bool ok = true;
      for (int k = 0; k < d; ++k) {
        q[k] += rest % span - dilate;
        rest /= span;
        ok = ok && q[k] >= 0 && q[k] < K;
      }
      if (ok && cells.insert(index_of(q)).second) cell_list.push_back(q);
    }
  std::sort(cell_list.begin(), cell_list.end());  // a deterministic order
  Region reg;
  reg.kind = "tube";
  reg.domain = dom;
  reg.cells_per_axis = K;
  reg.dilate = dilate;
  for (const auto& c : cell_list) {
    Box b{dom.lo, dom.hi};
    for (int k = 0; k < d; ++k) {
      const double w = dom.hi[k] - dom.lo[k];
      b.lo[k] = c[k] == 0 ? dom.lo[k] : dom.lo[k] + w * static_cast<double>(c[k]) / K;
      b.hi[k] = c[k] == K - 1 ? dom.hi[k] : dom.lo[k] + w * static_cast<double>(c[k] + 1) / K;
    }
    reg.cells.push_back(b);
  }
  st.cells = reg.cells.size();
  reg.volume_fraction_of_domain = static_cast<double>(st.cells) / total;
  (void)m;
  if (stats) *stats = st;
  return reg;
}

Region tube_region_from_csv(const Model& model, const std::string& csv, int cells_per_axis, int dilate,
                            TubeStats* stats) {
  TubeStats st;
  Region region = tube_region(model, read_points_csv(csv, model.n, model.m), cells_per_axis, dilate, &st);
  region.data_file = csv;
  if (region.cells.empty())
    throw InputError(csv, "", "no observed point lies in the domain box (" + std::to_string(st.outside) + " outside)",
                     "check the CSV's columns and the checkpoint's domain");
  if (stats) *stats = st;
  return region;
}

}  // namespace asnde
