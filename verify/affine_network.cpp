// The network's forward pass and its forward-mode tangents on affine forms
// (the specialization Network::forward<Affine> declared in verify/affine.hpp).
//
// Inside the network, forms are long: besides the box's input symbols they get a
// fresh symbol for every nonlinear error (DeepZ-style zonotopes): the remainder
// of each neuron's activation, and (FreshSymbols::kAll) of each product of an
// activation slope with a tangent entry. A fresh symbol stands for one real
// quantity known to lie in [-1, 1] times its coefficient, used consistently
// by every form that carries it, so its contributions propagate through the next
// layers' weights with their signs (the weights' cancellations are kept) instead
// of through |W| as a remainder would. At the network's outputs the fresh symbols
// are folded into the remainder of the short forms that the rest of the residual
// uses.
//
// Layout: the forms of a layer are the columns of a (1 + symbols) x width matrix
// (the centre first), so each layer is one matrix product per group of forms.
// Rounding: Y = X W^T errs, per coefficient, by at most gamma_{k+1} (|X| |W|^T)
// (Higham's dot-product bound, any order, FMA included); summed over a form's
// coefficients (each multiplies an |eps| <= 1) that is gamma_{k+1} times the
// form's coefficient magnitudes pushed through |W|, which goes into the form's
// remainder together with |W| times the incoming remainders, both inflated for
// their own rounding.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <vector>

#include "verify/affine.hpp"
#include "models/error.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/graph_scalars.hpp"
#include "verify/long_affine.hpp"
#include "verify/neuron_forms.hpp"

namespace asnde {

namespace {

using affine_detail::kU;
using affine_detail::abs_sum;
using affine_detail::up;



using rounding::gamma;
using namespace neuron_forms;

// A group of forms in a reusable buffer: coefficients (rows: centre, then
// symbols; one column per form; the top-left D x k corner is in use) and
// remainders. Buffers live per thread and only grow, so bounding a box does not
// allocate.
struct Forms {
  Eigen::MatrixXd C;
  Eigen::VectorXd e;
  // Exactly `rows` rows, so that every column lies where it did the last time
  // (see WorkspaceCache); at least `cols` columns.
  void reserve(Eigen::Index rows, Eigen::Index cols) {
    if (C.rows() != rows || C.cols() < cols) C.resize(rows, std::max(cols, C.cols()));
    if (e.size() < cols) e.resize(cols);
  }
};

// sum_j |C_jk| over the first `rows` rows of each of the first `cols` columns, in
// abs_sum's fixed order: the buffers' row count depends on what this thread
// evaluated before, so a column's alignment does, and Eigen's reductions would
// round differently with it.
Eigen::VectorXd column_abs_sums(const Eigen::MatrixXd& C, Eigen::Index rows, Eigen::Index cols) {
  Eigen::VectorXd mag(cols);
  for (Eigen::Index k = 0; k < cols; ++k) mag[k] = abs_sum(C.col(k).data(), rows);
  return mag;
}

// Y = W X for the k_in forms X -> k_out forms, rigorous (see above); rows D..Dn of
// Y are zeroed (room for the layer's fresh symbols).
void multiply(const Eigen::MatrixXd& W, const Eigen::MatrixXd& Wabs, const Forms& X, Eigen::Index D, Eigen::Index Dn,
              Forms& Y) {
  const Eigen::Index kin = W.cols(), kout = W.rows();
  const double g = gamma(static_cast<double>(kin + 1)), g2 = 1 + gamma(static_cast<double>(kin + 2));
  Y.C.topLeftCorner(D, kout).noalias() = X.C.topLeftCorner(D, kin) * W.transpose();
  Y.C.block(D, 0, Dn - D, kout).setZero();
  const Eigen::VectorXd mag = column_abs_sums(X.C, D, kin);
  Y.e.head(kout).noalias() = Wabs * (X.e.head(kin) + g * mag);
  for (Eigen::Index i = 0; i < kout; ++i) Y.e[i] = up(Y.e[i] * g2);
}

// Tangent forms split in two row blocks: the rows they share with the values
// (centre, input symbols, the activations' fresh symbols) and their own rows (the
// fresh symbols of their own slope x tangent products, which no other group of
// forms carries). Only the rows a group can hold are multiplied.
struct Split {
  Forms S, O;
};

// Y = W X for split forms: both blocks multiplied, the remainder (kept in S.e)
// from both.
void multiply_split(const Eigen::MatrixXd& W, const Eigen::MatrixXd& Wabs, const Split& X, Eigen::Index Ds,
                    Eigen::Index Dsn, Eigen::Index Do, Eigen::Index Don, Split& Y) {
  const Eigen::Index kin = W.cols(), kout = W.rows();
  const double g = gamma(static_cast<double>(kin + 1)), g2 = 1 + gamma(static_cast<double>(kin + 2));
  Y.S.C.topLeftCorner(Ds, kout).noalias() = X.S.C.topLeftCorner(Ds, kin) * W.transpose();
  Y.S.C.block(Ds, 0, Dsn - Ds, kout).setZero();
  Eigen::VectorXd mag = column_abs_sums(X.S.C, Ds, kin);
  if (Do > 0) {
    Y.O.C.topLeftCorner(Do, kout).noalias() = X.O.C.topLeftCorner(Do, kin) * W.transpose();
    mag += column_abs_sums(X.O.C, Do, kin);
  }
  Y.O.C.block(Do, 0, Don - Do, kout).setZero();
  Y.S.e.head(kout).noalias() = Wabs * (X.S.e.head(kin) + g * mag);
  for (Eigen::Index i = 0; i < kout; ++i) Y.S.e[i] = up(Y.S.e[i] * g2);
}

struct Workspace {
  Forms V, Vn, P;
  std::vector<Split> T, Tn, dP;
  std::vector<double> slope, score, alt, alt2;
  std::vector<Eigen::Index> order;
  std::vector<char> keep;
};



// Zonotope order reduction of rows [first, first + count) of the given groups of
// forms: keeps the `budget` rows of largest total magnitude and folds the others
// into each form's remainder (|coefficient| per form: sound, since each
// |eps| <= 1); group g's remainders are *rem[g]. Returns the new row count.
Eigen::Index reduce_rows(Workspace& w, const std::vector<Forms*>& groups, const std::vector<Eigen::VectorXd*>& rem,
                         Eigen::Index first, Eigen::Index count, Eigen::Index k, Eigen::Index budget) {
  if (count <= budget) return count;
  w.score.assign(static_cast<std::size_t>(count), 0.0);
  for (Forms* f : groups)
    for (Eigen::Index i = 0; i < k; ++i) {
      const double* c = f->C.col(i).data() + first;
      for (Eigen::Index j = 0; j < count; ++j) w.score[static_cast<std::size_t>(j)] += std::fabs(c[j]);
    }
  w.order.resize(static_cast<std::size_t>(count));
  for (Eigen::Index j = 0; j < count; ++j) w.order[static_cast<std::size_t>(j)] = j;
  std::stable_sort(w.order.begin(), w.order.end(), [&](Eigen::Index a, Eigen::Index b) {
    return w.score[static_cast<std::size_t>(a)] > w.score[static_cast<std::size_t>(b)];
  });
  w.keep.assign(static_cast<std::size_t>(count), 0);
  for (Eigen::Index j = 0; j < budget; ++j) w.keep[static_cast<std::size_t>(w.order[static_cast<std::size_t>(j)])] = 1;
  for (std::size_t g = 0; g < groups.size(); ++g)
    for (Eigen::Index i = 0; i < k; ++i) {
      double* c = groups[g]->C.col(i).data() + first;
      double folded = 0;
      Eigen::Index to = 0;
      for (Eigen::Index j = 0; j < count; ++j) {
        if (w.keep[static_cast<std::size_t>(j)]) c[to++] = c[j];
        else folded += std::fabs(c[j]);
      }
      (*rem[g])[i] = up((*rem[g])[i] + folded);
    }
  return budget;
}


// A short form from a long one: the first d symbols kept, the rest folded in.
Affine fold(const double* a, Eigen::Index D, int d, double e, double scale, double offset) {
  Affine x;
  x.c = a[0];
  for (int j = 0; j < d; ++j) x.a[j] = a[j + 1];
  double extra = 0;
  for (Eigen::Index j = d + 1; j < D; ++j) extra += std::fabs(a[j]);
  x.e = up(e + extra);
  x = scaled(x, scale);
  return offset != 0 ? x + Affine(offset) : x;
}

int active_symbols(const Affine& x) {
  for (int i = kAffineSymbols; i > 0; --i)
    if (x.a[i - 1] != 0) return i;
  return 0;
}

}  // namespace

namespace {
const BounderOptions kDefaultBounderOptions;
thread_local const BounderOptions* t_bounder_options = nullptr;
}  // namespace

ScopedBounderOptions::ScopedBounderOptions(const BounderOptions& o) : previous_(t_bounder_options) {
  t_bounder_options = &o;
}
ScopedBounderOptions::~ScopedBounderOptions() { t_bounder_options = previous_; }
const BounderOptions& ScopedBounderOptions::current() {
  return t_bounder_options ? *t_bounder_options : kDefaultBounderOptions;
}

const char* fresh_symbols_name(FreshSymbols f) {
  return f == FreshSymbols::kAll ? "all" : f == FreshSymbols::kValues ? "values" : "none";
}

namespace {

// The zonotope pass itself, on the inputs' short forms: leaves the outputs' long
// forms (before output scaling) in w.V (values) and w.T[q] (tangent q), with
// their row counts.
// A thread's workspaces, one per row layout (shared rows, own rows). The
// buffers' row counts fix where each column lies, and with it how Eigen's
// vectorized kernels group their sums: a workspace shared by networks of
// different sizes would round a network's pass differently depending on what
// the thread evaluated before, and the verifier's results would depend on the
// thread schedule and on earlier runs in the process. Kept for the last eight
// layouts (a model has two networks).
struct WorkspaceCache {
  std::vector<std::pair<std::pair<Eigen::Index, Eigen::Index>, std::unique_ptr<Workspace>>> entries;
  Workspace& get(Eigen::Index shared_rows, Eigen::Index own_rows) {
    const std::pair<Eigen::Index, Eigen::Index> key{shared_rows, own_rows};
    for (auto& [k, w] : entries)
      if (k == key) return *w;
    if (entries.size() >= 8) entries.erase(entries.begin());
    entries.emplace_back(key, std::make_unique<Workspace>());
    return *entries.back().second;
  }
};

struct PassShape {
  int d = 0;                        // input symbols in use (rows 1..d)
  Eigen::Index Md = 0, Mc = 0;      // their monomials (rows d+1..d+Md) and cubic symbols (the next Mc)
  Eigen::Index D0 = 1, Ds = 1, Do = 0;  // rows: input block, shared block end, own rows per tangent group
  Workspace* w = nullptr;           // the workspace holding the pass's forms
};

PassShape forward_pass(const Network& net, const Vec<Affine>& v, const Mat<Affine>& dv, WorkspaceCache& cache) {
  const BounderOptions& settings = ScopedBounderOptions::current();
  const FreshSymbols mode = settings.fresh_symbols;
  const Eigen::Index k0 = net.input_width(), p = dv.cols();
  int d = 0;
  for (Eigen::Index i = 0; i < v.size(); ++i) d = std::max(d, active_symbols(v[i]));
  for (Eigen::Index i = 0; i < dv.size(); ++i) d = std::max(d, active_symbols(dv(i)));
  // Second order: the inputs' monomials follow them (rows d+1..d+Md); third
  // order: their cubic symbols follow those (Mc rows), for at most
  // settings.third_order_inputs input symbols.
  const bool so = settings.second_order;
  const Eigen::Index Md = so ? affine_detail::monomial_count(d) : 0;
  const bool third = so && d > 0 && d <= settings.third_order_inputs && d <= affine_detail::kMaxCubicInputs;
  const Eigen::Index Mc = third ? affine_detail::cubic_count(d) : 0;
  const Eigen::Index D0 = 1 + d + Md + Mc;
  const Rows rows{d, Md, Mc};

  // Row capacities: shared rows (D0 and the activations' fresh symbols), own rows
  // of each tangent group (its products' fresh symbols).
  Eigen::Index Smax = D0, Omax = 0, kmax = k0;
  for (const Layer& layer : net.layers) {
    const Eigen::Index k = layer.weight.rows();
    kmax = std::max(kmax, k);
    if (layer.activation == Activation::kIdentity) continue;
    if (mode != FreshSymbols::kNone) Smax += k;
    if (mode == FreshSymbols::kAll) Omax += k;
  }
  Workspace& w = cache.get(Smax, Omax);
  const std::size_t P = static_cast<std::size_t>(p);
  w.T.resize(P);
  w.Tn.resize(P);
  w.dP.resize(P);
  for (Forms* f : {&w.V, &w.Vn, &w.P}) f->reserve(Smax, kmax);
  for (std::size_t q = 0; q < P; ++q)
    for (Split* f : {&w.T[q], &w.Tn[q], &w.dP[q]}) {
      f->S.reserve(Smax, kmax);
      f->O.reserve(std::max<Eigen::Index>(Omax, 1), kmax);
    }
  w.slope.resize(static_cast<std::size_t>(Smax));
  if (so) w.alt2.resize(static_cast<std::size_t>(Smax));

  // z_0 = (v - mean) / std and its tangents dv / std.
  auto put = [&](const Affine& a, Forms& f, Eigen::Index col) {
    f.C(0, col) = a.c;
    for (int j = 0; j < d; ++j) f.C(1 + j, col) = a.a[j];
    for (Eigen::Index j = 1 + d; j < D0; ++j) f.C(j, col) = 0.0;
    f.e[col] = a.e;
  };
  for (Eigen::Index i = 0; i < k0; ++i) {
    put(divided(v[i] - Affine(net.input_mean[i]), net.input_std[i]), w.V, i);
    for (Eigen::Index q = 0; q < p; ++q) put(divided(dv(i, q), net.input_std[i]), w.T[static_cast<std::size_t>(q)].S, i);
  }

  Eigen::Index Ds = D0, Do = 0;
  const Eigen::Index budget = std::max(0, settings.fresh_symbol_budget);
  std::vector<Forms*> shared_groups;
  std::vector<Eigen::VectorXd*> shared_rems;
  for (const Layer& layer : net.layers) {
    const Eigen::MatrixXd Wabs = layer.weight.cwiseAbs();
    const Eigen::Index k = layer.weight.rows();
    const bool nonlinear = layer.activation != Activation::kIdentity;
    const bool fresh_values = nonlinear && mode != FreshSymbols::kNone;
    const bool fresh_tangents = nonlinear && mode == FreshSymbols::kAll;
    const Eigen::Index Dsn = Ds + (fresh_values ? k : 0), Don = Do + (fresh_tangents ? k : 0);
    multiply(layer.weight, Wabs, w.V, Ds, Dsn, w.P);
    for (std::size_t q = 0; q < P; ++q) multiply_split(layer.weight, Wabs, w.T[q], Ds, Dsn, Do, Don, w.dP[q]);
    // Bias.
    for (Eigen::Index i = 0; i < k; ++i) {
      w.P.C(0, i) += layer.bias[i];
      w.P.e[i] = up(w.P.e[i] + kU * std::fabs(w.P.C(0, i)));
    }
    double* slope = w.slope.data();
    for (Eigen::Index i = 0; i < k; ++i) {
      const Long pre{w.P.C.col(i).data(), Dsn, w.P.e[i]};
      double* out = w.Vn.C.col(i).data();
      double& out_e = w.Vn.e[i];
      out_e = 0;
      double slope_e = 0;
      switch (layer.activation) {
        case Activation::kIdentity:
          std::copy(pre.a, pre.a + Dsn, out);
          out_e = pre.e;
          std::fill(slope, slope + Dsn, 0.0);
          slope[0] = 1.0;
          break;
        case Activation::kTanh:
        case Activation::kSigmoid: {
          const bool sg = layer.activation == Activation::kSigmoid;
          // tanh or sigmoid at the centre and over the range, for all four Taylor forms.
          Expansion ex;
          double rem;
          if (so) {
            ex = sg ? expansion<affine_detail::SigmoidFns>(pre, rows) : expansion<affine_detail::TanhFns>(pre, rows);
            rem = sg ? value_forms_into<affine_detail::SigmoidFns>(pre, rows, ex, out, w.alt2.data())
                     : value_forms_into<affine_detail::TanhFns>(pre, rows, ex, out, w.alt2.data());
          } else {
            rem = sg ? activation_long<affine_detail::SigmoidFns>(pre, out)
                     : activation_long<affine_detail::TanhFns>(pre, out);
          }
          if (fresh_values) out[Ds + i] = rem; else out_e = rem;
          slope_e = slope_from_value(Long{out, Dsn, out_e}, sg, slope);
          if (so) {
            const double e2 = slope_from_value_second(Long{out, Dsn, out_e}, rows, sg, w.alt2.data());
            if (e2 < slope_e) {
              std::copy(w.alt2.data(), w.alt2.data() + Dsn, slope);
              slope_e = e2;
            }
          }
          if (so) {
            // The slope's own second-order form (its Taylor expansion in the
            // pre-activation), against the one from the value, which also
            // carries the value's fresh symbol (counted with it here).
            // In a third-order pass, the slope's own third-order form too.
            const double own = fresh_values ? std::fabs(slope[Ds + i]) : 0.0;
            bool from_value = true;
            const double e3 =
                sg ? activation_second<affine_detail::SigmoidSlopeFns>(pre, rows, ex, w.alt2.data(), slope_e + own)
                   : activation_second<affine_detail::TanhSlopeFns>(pre, rows, ex, w.alt2.data(), slope_e + own);
            if (e3 < slope_e + own) {
              std::copy(w.alt2.data(), w.alt2.data() + Dsn, slope);
              slope_e = e3;
              from_value = false;
            }
            if (Mc > 0) {
              double kept = 0;
              const double beat = slope_e + (from_value ? own : 0.0);
              const double e4 =
                  sg ? activation_third<affine_detail::SigmoidSlopeFns>(pre, rows, ex, w.alt2.data(), &kept, beat)
                     : activation_third<affine_detail::TanhSlopeFns>(pre, rows, ex, w.alt2.data(), &kept, beat);
              if (e4 + 0.5 * kept < beat) {
                std::copy(w.alt2.data(), w.alt2.data() + Dsn, slope);
                slope_e = e4;
              }
            }
          }
          {
            // The slope linearized directly over the pre-activation's range: a
            // smaller remainder where the centre is moderate (for tanh about 0.3 to
            // 1), where 1 - t^2 from the value form pays the value's radius squared.
            w.alt.resize(static_cast<std::size_t>(Smax));
            // (Not made where the linearization floor shows it cannot beat slope_e.)
            const double alt_e = sg ? activation_long<affine_detail::SigmoidSlopeFns>(pre, w.alt.data(), slope_e)
                                    : activation_long<affine_detail::TanhSlopeFns>(pre, w.alt.data(), slope_e);
            if (alt_e < slope_e) {
              std::copy(w.alt.data(), w.alt.data() + Dsn, slope);
              slope_e = alt_e;
            }
          }
          break;
        }
        case Activation::kSoftplus:
          if (layer.activation_param == 1.0) {
            // sigmoid at the centre and over the range, for the value's and the slope's forms.
            const Expansion ex = so ? expansion<affine_detail::SoftplusFns>(pre, rows) : Expansion{};
            const double rem = so ? value_forms_into<affine_detail::SoftplusFns>(pre, rows, ex, out, w.alt2.data())
                                  : activation_long<affine_detail::SoftplusFns>(pre, out);
            if (fresh_values) out[Ds + i] = rem; else out_e = rem;
            slope_e = so ? value_forms_into<affine_detail::SigmoidFns>(pre, rows, ex, slope, w.alt2.data())
                         : activation_long<affine_detail::SigmoidFns>(pre, slope);
            break;
          }
          [[fallthrough]];  // softplus with beta != 1: the generic bounds
        default: {
          // The 1.1 activations: first-order forms of the value and of the slope
          // (verify/activation_bounds.hpp; the Clarke hull at a kink).
          const double rem = generic_activation_long(pre, layer.activation, layer.activation_param, false, out);
          if (fresh_values) out[Ds + i] = rem; else out_e = rem;
          slope_e = generic_activation_long(pre, layer.activation, layer.activation_param, true, slope);
          break;
        }
      }
      const SlopeProduct s(Long{slope, Dsn, slope_e}, so ? &rows : nullptr);
      for (std::size_t q = 0; q < P; ++q) {
        Split& src = w.dP[q];
        Split& dst = w.Tn[q];
        double* oS = dst.S.C.col(i).data();
        double* oO = dst.O.C.col(i).data();
        const double rem = s.times(src.S.C.col(i).data(), src.O.C.col(i).data(), Don, src.S.e[i], oS, oO);
        if (fresh_tangents) {
          oO[Do + i] = rem;
          dst.S.e[i] = 0;
        } else {
          dst.S.e[i] = rem;
        }
      }
    }
    std::swap(w.V, w.Vn);
    std::swap(w.T, w.Tn);
    // Order reduction: the shared rows over all groups at once, each group's own
    // rows on their own (no other group carries them).
    shared_groups.assign({&w.V});
    shared_rems.assign({&w.V.e});
    for (std::size_t q = 0; q < P; ++q) shared_groups.push_back(&w.T[q].S), shared_rems.push_back(&w.T[q].S.e);
    Ds = D0 + reduce_rows(w, shared_groups, shared_rems, D0, Dsn - D0, k, budget);
    Eigen::Index own = Don;
    for (std::size_t q = 0; q < P; ++q) own = reduce_rows(w, {&w.T[q].O}, {&w.T[q].S.e}, 0, Don, k, budget);
    Do = own;
  }
  PassShape shape;
  shape.d = d;
  shape.Md = Md;
  shape.Mc = Mc;
  shape.D0 = D0;
  shape.Ds = Ds;
  shape.Do = Do;
  shape.w = &w;
  return shape;
}

thread_local std::size_t t_next_long_symbol = 0;
thread_local LongMonomials t_long_monomials;

}  // namespace

void set_next_long_symbol(std::size_t next) { t_next_long_symbol = next; }
std::size_t next_long_symbol() { return t_next_long_symbol; }
void set_long_monomials(LongMonomials layout) { t_long_monomials = layout; }
const LongMonomials& long_monomials() { return t_long_monomials; }

template <>
void Network::forward<Affine>(const Vec<Affine>& v, const Mat<Affine>& dv, Vec<Affine>& y, Mat<Affine>& dy) const {
  if (graph) {
    // An ONNX graph: the generic scalar pass (each nonlinear error goes to the
    // remainder; no fresh symbols).
    graph->forward<Affine>(v, dv, y, dy);
    return;
  }
  thread_local WorkspaceCache cache;
  const PassShape sh = forward_pass(*this, v, dv, cache);
  const Workspace& w = *sh.w;
  const int d = sh.d;
  const Eigen::Index Ds = sh.Ds, Do = sh.Do, p = dv.cols();
  const Eigen::Index out = output_width();
  y.resize(out);
  dy.resize(out, p);
  for (Eigen::Index i = 0; i < out; ++i) {
    y[i] = fold(w.V.C.col(i).data(), Ds, d, w.V.e[i], output_scale[i], output_offset[i]);
    for (Eigen::Index q = 0; q < p; ++q) {
      const Split& t = w.T[static_cast<std::size_t>(q)];
      double own = 0;
      for (Eigen::Index j = 0; j < Do; ++j) own += std::fabs(t.O.C(j, i));
      dy(i, q) = fold(t.S.C.col(i).data(), Ds, d, up(t.S.e[i] + own), output_scale[i], 0.0);
    }
  }
}


template <>
void Network::forward<LongAffine>(const Vec<LongAffine>& v, const Mat<LongAffine>& dv, Vec<LongAffine>& y,
                                  Mat<LongAffine>& dy) const {
  // The inputs as short forms (their symbols beyond the short range, if any, are
  // folded into their remainders).
  // With a monomial layout the pass's input symbols must be the layout's (x, u)
  // symbols: inputs that carry other symbols (a closed loop's u = k(x) + v holds
  // the controller's fresh ones) have those folded into their remainders too.
  const int keep = t_long_monomials.nu > 0 ? std::min<int>(kAffineSymbols, static_cast<int>(t_long_monomials.nu))
                                           : kAffineSymbols;
  Vec<Affine> vs(v.size());
  Mat<Affine> dvs(dv.rows(), dv.cols());
  for (Eigen::Index i = 0; i < v.size(); ++i) vs[i] = fold_to_affine(v[i], keep);
  for (Eigen::Index i = 0; i < dv.size(); ++i) dvs(i) = fold_to_affine(dv(i), keep);
  if (graph) {
    // An ONNX graph: the short forms' pass, its results as long forms of the
    // same input symbols (the graph's nonlinear errors are in the remainders).
    Vec<Affine> ys;
    Mat<Affine> dys;
    graph->forward<Affine>(vs, dvs, ys, dys);
    y.resize(ys.size());
    dy.resize(dys.rows(), dys.cols());
    for (Eigen::Index i = 0; i < ys.size(); ++i) y[i] = LongAffine(ys[i]);
    for (Eigen::Index i = 0; i < dys.size(); ++i) dy(i) = LongAffine(dys(i));
    return;
  }
  thread_local WorkspaceCache cache;
  const PassShape sh = forward_pass(*this, vs, dvs, cache);
  const Workspace& w = *sh.w;
  const Eigen::Index p = dv.cols(), shared = sh.Ds - sh.D0;
  // The global symbol numbers: inputs 0..d-1, then this pass's shared fresh
  // symbols, then each tangent group's own.
  const std::size_t base = t_next_long_symbol;
  if (static_cast<std::size_t>(sh.d) > base)
    throw InternalError("Network::forward<LongAffine>: set_next_long_symbol below the input symbols");
  t_next_long_symbol = base + static_cast<std::size_t>(shared + p * sh.Do);
  // The pass's monomials (of its d input symbols) go to the global monomial
  // symbols (of the layout's nu); without a layout they are folded into the remainder.
  // The cubic symbols likewise, where the layout keeps them (else folded).
  const LongMonomials& ml = t_long_monomials;
  const Eigen::Index Md = sh.Md, Mc = sh.Mc;
  const Eigen::Index nu = static_cast<Eigen::Index>(ml.nu);
  const bool place = Md > 0 && ml.nu >= static_cast<std::size_t>(sh.d) &&
                     ml.base + static_cast<std::size_t>(ml.symbols()) <= base;
  if (Md > 0 && !place && ml.nu > 0)
    throw InternalError("Network::forward<LongAffine>: the monomial layout does not hold the pass's inputs");
  const bool place_cubic = place && Mc > 0 && ml.cubic;
  const std::size_t cubic_base = ml.base + static_cast<std::size_t>(affine_detail::monomial_count(nu));
  auto shared_part = [&](const double* col, std::size_t len, LongAffine& out) {
    out.c = col[0];
    out.a.assign(len, 0.0);
    for (int j = 0; j < sh.d; ++j) out.a[static_cast<std::size_t>(j)] = col[1 + j];
    for (Eigen::Index r = 0; r < shared; ++r) out.a[base + static_cast<std::size_t>(r)] = col[sh.D0 + r];
    double folded = 0;
    // The monomial rows exist only in a second-order pass (Md > 0); a
    // first-order pass has none, and its rows after the inputs are fresh
    // symbols (reading them as monomials read past short columns: found by
    // tests/fuzz/fuzz_cert on a certificate without settings.second_order).
    for (Eigen::Index k = 0; Md > 0 && k < sh.d; ++k)
      for (Eigen::Index l = k; l < sh.d; ++l) {
        const double v = col[1 + sh.d + affine_detail::monomial_index(k, l, sh.d)];
        if (place)
          out.a[ml.base + static_cast<std::size_t>(
                              affine_detail::monomial_index(k, l, static_cast<Eigen::Index>(ml.nu)))] = v;
        else
          folded += std::fabs(v);
      }
    for (Eigen::Index k = 0; Mc > 0 && k < sh.d; ++k)
      for (Eigen::Index l = k; l < sh.d; ++l)
        for (Eigen::Index m = l; m < sh.d; ++m) {
          const double v = col[1 + sh.d + Md + affine_detail::cubic_index(k, l, m, sh.d)];
          if (place_cubic)
            out.a[cubic_base + static_cast<std::size_t>(affine_detail::cubic_index(k, l, m, nu))] = v;
          else
            folded += std::fabs(v);
        }
    return folded;
  };
  const Eigen::Index out = output_width();
  y.resize(out);
  dy.resize(out, p);
  for (Eigen::Index i = 0; i < out; ++i) {
    LongAffine t;
    const double fv = shared_part(w.V.C.col(i).data(), base + static_cast<std::size_t>(shared), t);
    t.e = fv > 0 ? up(w.V.e[i] + fv) : w.V.e[i];
    t = scaled(t, output_scale[i]);
    y[i] = output_offset[i] != 0 ? t + LongAffine(output_offset[i]) : t;
    for (Eigen::Index q = 0; q < p; ++q) {
      const Split& g = w.T[static_cast<std::size_t>(q)];
      const std::size_t own = base + static_cast<std::size_t>(shared + q * sh.Do);
      LongAffine dt;
      const double ft = shared_part(g.S.C.col(i).data(), own + static_cast<std::size_t>(sh.Do), dt);
      for (Eigen::Index j = 0; j < sh.Do; ++j) dt.a[own + static_cast<std::size_t>(j)] = g.O.C(j, i);
      dt.e = ft > 0 ? up(g.S.e[i] + ft) : g.S.e[i];
      dy(i, q) = scaled(dt, output_scale[i]);
    }
  }
}

}  // namespace asnde
