#include "verify/region.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "models/error.hpp"
#include "models/sha256.hpp"
#include "sampling/csv.hpp"

namespace asnde {

namespace {
// The largest tube: its cells are the branch and bound's first boxes.
constexpr std::size_t kMaxTubeCells = 4000000;

// The box dilation of a set of grid cells along one axis: every cell within D
// steps along axis k (stride = K^k in the ids) of one of the set. The cells of a
// line (all coordinates but k equal) are consecutive once sorted by (line, c_k),
// and their dilated intervals are merged, so every cell is emitted once and the
// work and memory are the result's size, never the grid's.
std::vector<std::uint64_t> dilate_axis(const std::vector<std::uint64_t>& cells, std::uint64_t stride, long K,
                                       long D, std::size_t cap) {
  std::vector<std::pair<std::uint64_t, long>> by_line;
  by_line.reserve(cells.size());
  for (std::uint64_t id : cells) {
    const long c = static_cast<long>((id / stride) % static_cast<std::uint64_t>(K));
    by_line.emplace_back(id - static_cast<std::uint64_t>(c) * stride, c);
  }
  std::sort(by_line.begin(), by_line.end());
  std::vector<std::uint64_t> out;
  std::size_t i = 0;
  while (i < by_line.size()) {
    const std::uint64_t line = by_line[i].first;
    long from = -1, to = -2;  // the current merged interval of the line
    auto emit = [&] {
      for (long c = from; c <= to; ++c) {
        if (out.size() >= cap)
          throw InputError("--dilate", "",
                           "the dilated tube has more than " + std::to_string(cap) + " cells",
                           "use fewer cells per axis (--cells) or a smaller dilation (--dilate)");
        out.push_back(line + static_cast<std::uint64_t>(c) * stride);
      }
    };
    for (; i < by_line.size() && by_line[i].first == line; ++i) {
      const long a = std::max(0L, by_line[i].second - D), b = std::min(K - 1, by_line[i].second + D);
      if (a > to + 1) {
        emit();
        from = a;
      }
      to = std::max(to, b);
    }
    emit();
  }
  std::sort(out.begin(), out.end());
  return out;
}
}  // namespace

Region tube_region(const Model& model, const PointTable& data, int K, int dilate, TubeStats* stats) {
  if (K < 1) throw InputError("--cells", "", "expected at least 1 cell per axis, found " + std::to_string(K));
  if (dilate < 0) throw InputError("--dilate", "", "expected a dilation >= 0 cells, found " + std::to_string(dilate));
  const int n = model.n, m = model.m, d = n + m;
  const Box dom = model.domain.joint();
  // The grid is never enumerated: cells are ids sum_k c_k K^k, which must fit in 63 bits.
  const double total = std::pow(static_cast<double>(K), d);
  if (!(static_cast<double>(d) * std::log2(static_cast<double>(K)) <= 62))
    throw InputError("--cells", "", "a grid of " + std::to_string(K) + "^" + std::to_string(d) + " cells is too fine",
                     "use fewer cells per axis (K^(n + m) below 2^62)");
  auto index_of = [&](const std::vector<long>& c) {
    std::uint64_t id = 0;
    for (int k = d - 1; k >= 0; --k) id = id * static_cast<std::uint64_t>(K) + static_cast<std::uint64_t>(c[k]);
    return id;
  };
  TubeStats st;
  std::vector<std::uint64_t> marked;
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
    marked.push_back(index_of(c));
  }
  std::sort(marked.begin(), marked.end());
  marked.erase(std::unique(marked.begin(), marked.end()), marked.end());
  st.marked_cells = marked.size();
  if (marked.size() > kMaxTubeCells)
    throw InputError("--cells", "", "the data visit more than " + std::to_string(kMaxTubeCells) + " cells",
                     "use fewer cells per axis (--cells)");
  // Dilation: every cell within `dilate` steps per axis of a marked one (a box of
  // side 2 dilate + 1 around it), the composition of the dilations along each
  // axis: d passes over the sparse set (never the grid, never a
  // (2 dilate + 1)^d loop per cell).
  const long D = std::min<long>(dilate, K - 1);  // farther reaches nothing more
  std::vector<std::uint64_t> cells = std::move(marked);
  std::uint64_t stride = 1;
  for (int k = 0; k < d; ++k) {
    if (D > 0) cells = dilate_axis(cells, stride, K, D, kMaxTubeCells);
    stride *= static_cast<std::uint64_t>(K);
  }
  std::vector<std::vector<long>> cell_list;
  cell_list.reserve(cells.size());
  for (std::uint64_t id : cells) {
    std::vector<long> q(d);
    std::uint64_t rest = id;
    for (int k = 0; k < d; ++k) {
      q[k] = static_cast<long>(rest % static_cast<std::uint64_t>(K));
      rest /= static_cast<std::uint64_t>(K);
    }
    cell_list.push_back(std::move(q));
  }
  std::sort(cell_list.begin(), cell_list.end());  // a deterministic order
  Region reg;
  reg.kind = "tube";
  reg.domain = dom;
  reg.cells_per_axis = K;
  reg.dilate = dilate;
  reg.cells.reserve(cell_list.size());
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
  {
    std::ifstream in(csv, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    region.data_sha256 = sha256_hex(bytes.str());
  }
  if (region.cells.empty())
    throw InputError(csv, "", "no observed point lies in the domain box (" + std::to_string(st.outside) + " outside)",
                     "check the CSV's columns and the checkpoint's domain");
  if (stats) *stats = st;
  return region;
}

RegionIndex::RegionIndex(const Region& region) : region_(region) {
  const Eigen::Index d = region.domain.size();
  grid_.assign(static_cast<std::size_t>(d), {});
  for (std::size_t c = 0; c < region.cells.size(); ++c) {
    const Box& b = region.cells[c];
    if (b.size() != d) continue;
    for (Eigen::Index k = 0; k < d; ++k) grid_[static_cast<std::size_t>(k)].push_back(b.lo[k]);
    cell_of_.emplace(std::vector<double>(b.lo.data(), b.lo.data() + d), static_cast<long>(c));
  }
  for (auto& g : grid_) {
    std::sort(g.begin(), g.end());
    g.erase(std::unique(g.begin(), g.end()), g.end());
  }
}

long RegionIndex::cell_holding(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) const {
  const Eigen::Index d = region_.domain.size();
  if (lo.size() != d || hi.size() != d) return -1;
  std::vector<double> key(static_cast<std::size_t>(d));
  for (Eigen::Index k = 0; k < d; ++k) {
    const auto& g = grid_[static_cast<std::size_t>(k)];
    auto it = std::upper_bound(g.begin(), g.end(), lo[k]);  // the first grid value > lo
    if (it == g.begin()) return -1;
    key[static_cast<std::size_t>(k)] = *(it - 1);
  }
  const auto found = cell_of_.find(key);
  if (found == cell_of_.end()) return -1;
  const Box& c = region_.cells[static_cast<std::size_t>(found->second)];
  for (Eigen::Index k = 0; k < d; ++k)
    if (!(c.lo[k] <= lo[k] && lo[k] <= hi[k] && hi[k] <= c.hi[k])) return -1;
  return found->second;
}

}  // namespace asnde
