#include "verify/network_bounds.hpp"

#include "verify/activation_bounds.hpp"
#include "verify/graph_scalars.hpp"
#include "models/network_impl.hpp"  // Network::forward<Interval> for the chains inside graphs

#include <cmath>
#include <limits>

namespace asnde {
namespace {

using rounding::kU;
constexpr double kEta = 0x1.0p-1074;  // the smallest subnormal: absolute error below the normal range
constexpr double kInf = std::numeric_limits<double>::infinity();

using rounding::gamma;

double up(double v) { return next_up(v); }

// An upper bound of a nonnegative quantity computed in round-to-nearest from a
// k-term nonnegative dot product (and a few more roundings), plus underflow.
double inflate(double v, double k) { return up(up(v * (1 + gamma(k + 3))) + (k + 1) * kEta); }

// [mid +- rad] for an Interval, rad rounded up.
void to_mid_rad(const Interval& x, double& mid, double& rad) {
  if (!std::isfinite(x.lo()) || !std::isfinite(x.hi())) {
    mid = 0;
    rad = kInf;
    return;
  }
  mid = 0.5 * x.lo() + 0.5 * x.hi();
  rad = up(std::max(up(x.hi() - mid), up(mid - x.lo())));
}

}  // namespace

Interval IntervalVector::operator[](Eigen::Index i) const {
  return Interval::outward(mid[i] - rad[i], mid[i] + rad[i]);
}

Interval IntervalMatrix::operator()(Eigen::Index i, Eigen::Index j) const {
  return Interval::outward(mid(i, j) - rad(i, j), mid(i, j) + rad(i, j));
}

IntervalVector from_ends(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  IntervalVector v{Eigen::VectorXd(lo.size()), Eigen::VectorXd(lo.size())};
  for (Eigen::Index i = 0; i < lo.size(); ++i) to_mid_rad(Interval(lo[i], hi[i]), v.mid[i], v.rad[i]);
  return v;
}

namespace {

// An ONNX graph: its generic pass in outward-rounded interval arithmetic.
NetworkEnclosure enclose_graph(const Graph& g, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  const Eigen::Index k = g.input_width;
  Vec<Interval> v(k);
  Mat<Interval> dv = Mat<Interval>::Constant(k, k, Interval(0.0));
  for (Eigen::Index i = 0; i < k; ++i) {
    v[i] = Interval(lo[i], hi[i]);
    dv(i, i) = Interval(1.0);
  }
  Vec<Interval> y;
  Mat<Interval> J;
  g.forward<Interval>(v, dv, y, J);
  NetworkEnclosure e;
  e.value = {Eigen::VectorXd(y.size()), Eigen::VectorXd(y.size())};
  e.jacobian = {Eigen::MatrixXd(J.rows(), J.cols()), Eigen::MatrixXd(J.rows(), J.cols())};
  for (Eigen::Index i = 0; i < y.size(); ++i) {
    to_mid_rad(y[i], e.value.mid[i], e.value.rad[i]);
    for (Eigen::Index j = 0; j < J.cols(); ++j) to_mid_rad(J(i, j), e.jacobian.mid(i, j), e.jacobian.rad(i, j));
  }
  return e;
}

}  // namespace

NetworkEnclosure enclose_network(const Network& net, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  if (net.graph) return enclose_graph(*net.graph, lo, hi);
  const Eigen::Index k0 = net.input_width();
  // Standardized inputs z = (v - mean) / std and J_0 = diag(1 / std), outward.
  IntervalVector z{Eigen::VectorXd(k0), Eigen::VectorXd(k0)};
  IntervalMatrix J{Eigen::MatrixXd::Zero(k0, k0), Eigen::MatrixXd::Zero(k0, k0)};
  for (Eigen::Index i = 0; i < k0; ++i) {
    const Interval s(net.input_std[i]);
    to_mid_rad((Interval(lo[i], hi[i]) - Interval(net.input_mean[i])) / s, z.mid[i], z.rad[i]);
    to_mid_rad(Interval(1.0) / s, J.mid(i, i), J.rad(i, i));
  }
  for (const Layer& layer : net.layers) {
    const Eigen::MatrixXd& W = layer.weight;
    const Eigen::MatrixXd Wabs = W.cwiseAbs();
    const auto k = static_cast<double>(W.cols());
    const Eigen::Index out = W.rows();
    // Pre-activation: [fl(W c + b) +- rad].
    const Eigen::VectorXd pmid = W * z.mid + layer.bias;
    const Eigen::VectorXd prad_raw =
        Wabs * z.rad + gamma(k + 1) * (Wabs * z.mid.cwiseAbs() + layer.bias.cwiseAbs());
    // W J: midpoints and radii.
    const Eigen::MatrixXd Pm = W * J.mid;
    const Eigen::MatrixXd Pr_raw = Wabs * J.rad + gamma(k) * (Wabs * J.mid.cwiseAbs());
    IntervalVector zn{Eigen::VectorXd(out), Eigen::VectorXd(out)};
    IntervalMatrix Jn{Eigen::MatrixXd(out, J.cols()), Eigen::MatrixXd(out, J.cols())};
    for (Eigen::Index i = 0; i < out; ++i) {
      const double prad = inflate(prad_raw[i], k + 1);
      const Interval pre = Interval::outward(pmid[i] - prad, pmid[i] + prad);
      Interval value, deriv;
      switch (layer.activation) {
        case Activation::kIdentity:
          value = pre;
          deriv = Interval(1.0);
          break;
        case Activation::kTanh:
          value = tanh(pre);
          deriv = tanh_derivative(pre);
          break;
        case Activation::kSigmoid:
          value = sigmoid(pre);
          deriv = sigmoid_derivative(pre);
          break;
        case Activation::kSoftplus:
          if (layer.activation_param == 1.0) {
            value = softplus(pre);
            deriv = sigmoid(pre);
            break;
          }
          [[fallthrough]];  // softplus with beta != 1
        default:  // the 1.1 activations (verify/activation_bounds.hpp; the Clarke hull at a kink)
          value = activation_value_over(layer.activation, layer.activation_param, pre);
          deriv = activation_slope_over(layer.activation, layer.activation_param, pre);
          break;
      }
      to_mid_rad(value, zn.mid[i], zn.rad[i]);
      double dm, dr;
      to_mid_rad(deriv, dm, dr);
      for (Eigen::Index j = 0; j < J.cols(); ++j) {
        const double pm = Pm(i, j), pr = inflate(Pr_raw(i, j), k);
        // [dm +- dr] [pm +- pr] inside [dm pm +- (|dm| pr + dr |pm| + dr pr + |dm pm| u)].
        const double m = dm * pm;
        Jn.mid(i, j) = m;
        Jn.rad(i, j) = inflate(std::fabs(dm) * pr + dr * std::fabs(pm) + dr * pr + std::fabs(m) * kU, 4);
      }
    }
    z = std::move(zn);
    J = std::move(Jn);
  }
  // Output scale and offset, elementwise.
  NetworkEnclosure e;
  const Eigen::Index out = z.size();
  e.value = {Eigen::VectorXd(out), Eigen::VectorXd(out)};
  e.jacobian = {Eigen::MatrixXd(out, J.cols()), Eigen::MatrixXd(out, J.cols())};
  for (Eigen::Index i = 0; i < out; ++i) {
    const Interval sc(net.output_scale[i]);
    to_mid_rad(Interval(net.output_offset[i]) + sc * z[i], e.value.mid[i], e.value.rad[i]);
    for (Eigen::Index j = 0; j < J.cols(); ++j) to_mid_rad(sc * J(i, j), e.jacobian.mid(i, j), e.jacobian.rad(i, j));
  }
  return e;
}

}  // namespace asnde
