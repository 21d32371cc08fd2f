#include "models/batched_residual.hpp"

#include <algorithm>
#include <vector>

#include "models/error.hpp"
#include "models/residual.hpp"
#include "models/small_eigen.hpp"
#include "models/vector_math.hpp"

namespace asnde {
namespace {

using MapM = Eigen::Map<Eigen::MatrixXd>;

// Scratch space of one thread, grown on demand and reused across blocks.
struct Workspace {
  std::vector<double> x_buf, p_buf, deriv;
  std::vector<double> f, fdir, M, Mdot;
  void reserve(std::size_t rows, std::size_t cols, std::size_t block) {
    if (x_buf.size() < rows * cols) x_buf.resize(rows * cols);
    if (p_buf.size() < rows * cols) p_buf.resize(rows * cols);
    if (deriv.size() < rows * block) deriv.resize(rows * block);
  }
};

Workspace& workspace() {
  static thread_local Workspace ws;
  return ws;
}

Eigen::Index max_width(const Network& net) {
  Eigen::Index w = net.input_width();
  for (const Layer& l : net.layers) w = std::max(w, l.weight.rows());
  return w;
}

// Runs the network's layers on X = [values | tangent blocks] (in x cols, in
// ws.x_buf) and leaves the raw outputs (before output scale / offset) in
// ws.x_buf, out x cols. B columns of values, then (cols / B - 1) tangent blocks.
void forward_block(const Network& net, Eigen::Index B, Eigen::Index cols, Workspace& ws) {
  Eigen::Index in = net.input_width();
  for (const Layer& layer : net.layers) {
    const Eigen::Index out = layer.weight.rows();
    MapM X(ws.x_buf.data(), in, cols);
    MapM P(ws.p_buf.data(), out, cols);
    P.noalias() = layer.weight * X;
    P.leftCols(B).colwise() += layer.bias;
    MapM Xn(ws.x_buf.data(), out, cols);
    if (layer.activation == Activation::kIdentity) {
      Xn = P;
    } else {
      // Values: act(pre); tangents: act'(pre) * (W tangent).
      activate_array(layer.activation, layer.activation_param, P.data(), Xn.data(), ws.deriv.data(), static_cast<std::size_t>(out * B));
      const MapM D(ws.deriv.data(), out, B);
      for (Eigen::Index t = B; t < cols; t += B) Xn.middleCols(t, B) = P.middleCols(t, B).cwiseProduct(D);
    }
    in = out;
  }
}

// Standardized inputs of a network for B points: column p of the value block is
// (v_p - mean) / std, written as the scalar path writes it.
template <class Fill>
void fill_inputs(const Network& net, Eigen::Index B, Eigen::Index cols, Workspace& ws, Fill&& value_of) {
  const Eigen::Index k = net.input_width();
  MapM X(ws.x_buf.data(), k, cols);
  for (Eigen::Index p = 0; p < B; ++p)
    for (Eigen::Index i = 0; i < k; ++i) X(i, p) = (value_of(i, p) - net.input_mean[i]) * (1.0 / net.input_std[i]);
}

// The per-point tail: S and its figures from A, B, M, Mdot; fixed size N when known.
template <int N>
void finish_point(const Model& model, const double* A_, const double* B_, const double* M_, const double* Mdot_,
                  bool with_b_u, PointSummary& s) {
  using MatN = Eigen::Matrix<double, N, N>;
  const int n = model.n, m = model.m;
  const Eigen::Map<const MatN> A(A_, n, n), M(M_, n, n), Mdot(Mdot_, n, n);
  const MatN MA = M * A;
  MatN T = Mdot + MA.transpose() + MA;
  T = (0.5 * (T + T.transpose())).eval();
  const MatN S = T + 2.0 * model.lambda * M;
  s.r = sym_eig_max(S);
  sym_eig_minmax(M, s.metric_eig_min, s.metric_eig_max);
  s.metric_cond = s.metric_eig_max / s.metric_eig_min;
  if (with_b_u && m > 0) {
    const Eigen::Map<const Eigen::MatrixXd> B(B_, n, m);
    s.b_u = std::sqrt(std::max(0.0, sym_eig_max(Eigen::MatrixXd(B.transpose() * M * B))));
  } else {
    s.b_u = 0;
  }
  if (model.E.cols() == n && model.E.isIdentity(0.0))
    s.b_w = std::sqrt(std::max(0.0, s.metric_eig_max));
  else
    s.b_w = std::sqrt(std::max(0.0, sym_eig_max(Eigen::MatrixXd(model.E.transpose() * M * model.E))));
  // rate: lambda_max(L^-1 T L^-T) with M = L L^T.
  const Eigen::LLT<MatN> llt(M);
  MatN C = llt.matrixL().solve(T);
  C = llt.matrixL().solve(C.transpose()).eval();
  C = (0.5 * (C + C.transpose())).eval();
  s.rate = -sym_eig_max(C) / 2.0;
}

using FinishFn = void (*)(const Model&, const double*, const double*, const double*, const double*, bool,
                          PointSummary&);

FinishFn finisher(int n) {
  switch (n) {
    case 1: return &finish_point<1>;
    case 2: return &finish_point<2>;
    case 3: return &finish_point<3>;
    case 4: return &finish_point<4>;
    default: return &finish_point<Eigen::Dynamic>;
  }
}

}  // namespace

BatchedResidual::BatchedResidual(const Model& model, EvalOptions options, bool with_b_u)
    : model_(model), options_(options), with_b_u_(with_b_u) {
  const Network& fn = model.f.net;
  field_dirs_ = model.n + (with_b_u && fn.reads_u() ? model.m : 0);
}

double BatchedResidual::matmul_flops_per_point() const {
  double flops = 0;
  auto net_flops = [&](const Network& net, int columns) {
    for (const Layer& l : net.layers) flops += 2.0 * double(l.weight.rows()) * double(l.weight.cols()) * columns;
  };
  if (!model_.f.net.empty()) net_flops(model_.f.net, 1 + field_dirs_);
  if (model_.metric.is_network()) net_flops(model_.metric.net, 2);
  return flops;
}

void BatchedResidual::evaluate(const double* z, std::size_t count, PointSummary* out) const {
  const auto d = static_cast<std::size_t>(model_.point_dim());
  if (model_.closed_loop() || model_.metric.is_dual() || model_.uses_graph()) {
    // A closed loop, a dual metric or an ONNX graph: the point evaluator, point by point (no
    // batched kernel for them yet), so the figures are the point figures exactly.
    const ResidualEvaluator eval(model_, options_);
    for (std::size_t i = 0; i < count; ++i) {
      out[i] = eval.summarize(eval.detail(z + i * d));
      if (!with_b_u_) out[i].b_u = 0;
    }
    return;
  }
  for (std::size_t first = 0; first < count; first += kBlock)
    evaluate_block(z + first * d, std::min(kBlock, count - first), out + first);
}

void BatchedResidual::evaluate_block(const double* z, std::size_t count, PointSummary* out) const {
  const int n = model_.n, m = model_.m;
  const auto d = static_cast<Eigen::Index>(model_.point_dim());
  const auto B = static_cast<Eigen::Index>(kBlock);
  Workspace& ws = workspace();
  // Point p of the padded block: the last real point repeats in the padding.
  auto zp = [&](Eigen::Index p) { return z + std::min<Eigen::Index>(p, static_cast<Eigen::Index>(count) - 1) * d; };

  // ---- vector field: f and its tangents along x (and u) -------------------
  const Network& fn = model_.f.net;
  const VectorField& vf = model_.f;
  std::vector<double>& F = ws.f;        // n x B
  std::vector<double>& FD = ws.fdir;    // (n x B) per direction: A columns, then B columns
  F.resize(static_cast<std::size_t>(n * B));
  FD.resize(static_cast<std::size_t>(n * B * std::max(1, field_dirs_)));
  MapM f(F.data(), n, B);
  for (Eigen::Index p = 0; p < B; ++p) {
    const double* zz = zp(p);
    const Eigen::Map<const Eigen::VectorXd> x(zz, n), u(zz + n, m);
    f.col(p) = vf.A0 * x + vf.B0 * u + vf.c;
  }
  if (!fn.empty()) {
    const Eigen::Index cols = B * (1 + field_dirs_);
    ws.reserve(static_cast<std::size_t>(std::max(max_width(fn), max_width(model_.metric.net))),
               static_cast<std::size_t>(std::max<Eigen::Index>(cols, 2 * B)), kBlock);
    fill_inputs(fn, B, cols, ws, [&](Eigen::Index i, Eigen::Index p) { return zp(p)[i]; });
    MapM X(ws.x_buf.data(), fn.input_width(), cols);
    // Tangent block t seeds input coordinate t (x_t, then u_{t-n}): d z / d v = 1 / std.
    for (int t = 0; t < field_dirs_; ++t) {
      auto blk = X.middleCols(B * (1 + t), B);
      blk.setZero();
      blk.row(t).setConstant(1.0 / fn.input_std[t]);
    }
    forward_block(fn, B, cols, ws);
    const MapM Y(ws.x_buf.data(), n, cols);
    for (Eigen::Index p = 0; p < B; ++p)
      f.col(p) += fn.output_offset + fn.output_scale.cwiseProduct(Y.col(p));
    for (int t = 0; t < field_dirs_; ++t) {
      MapM dir(FD.data() + t * n * B, n, B);
      dir = fn.output_scale.asDiagonal() * Y.middleCols(B * (1 + t), B);
    }
  }

  // ---- metric: M and Mdot, the derivative along (f, udot) ------------------
  const Metric& met = model_.metric;
  std::vector<double>& Mbuf = ws.M;
  std::vector<double>& Mdot = ws.Mdot;
  Mbuf.resize(static_cast<std::size_t>(n * n * B));
  Mdot.resize(static_cast<std::size_t>(n * n * B));
  if (!met.is_network()) {
    std::fill(Mdot.begin(), Mdot.end(), 0.0);
    const Eigen::MatrixXd M0 = met.kind == MetricKind::kIdentity ? Eigen::MatrixXd::Identity(n, n) : met.constant;
    for (Eigen::Index p = 0; p < B; ++p) std::copy(M0.data(), M0.data() + n * n, Mbuf.data() + p * n * n);
  } else {
    const Network& mn = met.net;
    const Eigen::Index cols = 2 * B;
    ws.reserve(static_cast<std::size_t>(max_width(mn)), static_cast<std::size_t>(cols), kBlock);
    fill_inputs(mn, B, cols, ws, [&](Eigen::Index i, Eigen::Index p) { return zp(p)[i]; });
    MapM X(ws.x_buf.data(), mn.input_width(), cols);
    for (Eigen::Index p = 0; p < B; ++p) {
      for (int i = 0; i < n; ++i) X(i, B + p) = f(i, p) * (1.0 / mn.input_std[i]);
      if (mn.reads_u())
        for (int j = 0; j < m; ++j)
          X(n + j, B + p) = options_.drop_dMdu_udot ? 0.0 : zp(p)[n + m + j] * (1.0 / mn.input_std[n + j]);
    }
    forward_block(mn, B, cols, ws);
    const MapM Y(ws.x_buf.data(), mn.output_width(), cols);
    const auto outputs = static_cast<int>(mn.output_width());
    Eigen::MatrixXd L(n, n), dL(n, n), G(n, n);
    for (Eigen::Index p = 0; p < B; ++p) {
      L.setZero();
      dL.setZero();
      for (int k = 0; k < outputs; ++k) {
        const Metric::FactorEntry e = met.factor_position(k);
        const double lk = mn.output_offset[k] + mn.output_scale[k] * Y(k, p);
        double slope;
        met.factor_entry(e, lk, L(e.row, e.col), slope);
        dL(e.row, e.col) = slope * (mn.output_scale[k] * Y(k, B + p));
      }
      MapM M(Mbuf.data() + p * n * n, n, n), Md(Mdot.data() + p * n * n, n, n);
      M.noalias() = L * L.transpose();
      M.diagonal().array() += met.eps;
      G.noalias() = dL * L.transpose();
      Md = G + G.transpose();
    }
  }

  // ---- per point: S and its figures -----------------------------------------
  const FinishFn finish = finisher(n);
  Eigen::MatrixXd A(n, n), Bm(n, m);
  for (std::size_t p = 0; p < count; ++p) {
    const auto pi = static_cast<Eigen::Index>(p);
    A = vf.A0;
    Bm = vf.B0;
    if (!fn.empty()) {
      for (int i = 0; i < n; ++i) A.col(i) += MapM(FD.data() + i * n * B, n, B).col(pi);
      if (with_b_u_ && fn.reads_u())
        for (int j = 0; j < m; ++j) Bm.col(j) += MapM(FD.data() + (n + j) * n * B, n, B).col(pi);
    }
    finish(model_, A.data(), Bm.data(), Mbuf.data() + pi * n * n, Mdot.data() + pi * n * n, with_b_u_, out[p]);
  }
}

}  // namespace asnde
