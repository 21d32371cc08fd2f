// Planted violations (in the spirit of SoundnessBench): generated models that
// contract with a margin everywhere but in one narrow region, where a bump in
// the vector field makes r > 0 (a proven point there). The verifier must never
// certify that point: not by a certified leaf, not by a certified cut part.
// Across n = 1..4, m = 1..2, tanh / sigmoid / softplus bumps, constant,
// network and network_full metrics, and bump widths from 1e-3 to 1e-6 of the
// box's width.
//
//   bench_soundness [--models N] [--boxes B] [--threads T]
//
// Prints a line per model class and the totals; exit status 1 if any planted
// point is certified (a soundness failure), 0 otherwise.
#include <omp.h>
#include "asnde/version.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>

#include "bench/bench_main.hpp"
#include "models/checkpoint.hpp"
#include "verify/branch_and_bound.hpp"
#include "verify/residual_bounds.hpp"

namespace {

using namespace asnde;

struct Planted {
  Model model;
  Eigen::VectorXd z;  // a point of the planted region, r > 0 proven there
  double width = 0;   // the bump's width relative to the box's
};

// A network of `in` inputs and `out` outputs with small random weights and the
// given output biases (the metric: M near its biases' factor).
Network small_network(std::mt19937_64& rng, int in, const Eigen::VectorXd& bias, Activation act) {
  std::normal_distribution<double> g(0, 1);
  Network net;
  net.inputs = NetworkInputs::kXU;
  net.input_mean = Eigen::VectorXd::Zero(in);
  net.input_std = Eigen::VectorXd::Ones(in);
  Layer h{Eigen::MatrixXd(4, in), Eigen::VectorXd(4), act};
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < in; ++c) h.weight(r, c) = 0.3 * g(rng);
    h.bias[r] = 0.3 * g(rng);
  }
  Layer o{Eigen::MatrixXd(bias.size(), 4), bias, Activation::kIdentity};
  for (Eigen::Index r = 0; r < bias.size(); ++r)
    for (int c = 0; c < 4; ++c) o.weight(r, c) = 0.02 * g(rng);
  net.layers = {h, o};
  net.output_scale = Eigen::VectorXd::Ones(bias.size());
  net.output_offset = Eigen::VectorXd::Zero(bias.size());
  return net;
}

Planted planted(int index, std::uint64_t seed) {
  std::mt19937_64 rng(seed + static_cast<std::uint64_t>(index) * 7919);
  std::uniform_real_distribution<double> u01(0, 1);
  const int n = 1 + index % 4, m = 1 + (index / 4) % 2;
  const Activation acts[] = {Activation::kTanh, Activation::kSigmoid, Activation::kSoftplus};
  const Activation act = acts[(index / 8) % 3];
  const MetricKind kinds[] = {MetricKind::kConstant, MetricKind::kNetwork, MetricKind::kNetworkFull};
  const MetricKind kind = kinds[(index / 24) % 3];
  const double rel = std::pow(10.0, -3.0 - (index % 7) / 2.0);  // 1e-3 .. 1e-6
  Planted p;
  p.width = rel;
  Model& md = p.model;
  md.name = "planted-" + std::to_string(index);
  md.n = n;
  md.m = m;
  md.lambda = 0.3;
  md.f.A0 = -Eigen::MatrixXd::Identity(n, n);
  md.f.B0 = Eigen::MatrixXd::Constant(n, m, 0.1);
  md.f.c = Eigen::VectorXd::Zero(n);
  md.E = Eigen::MatrixXd::Identity(n, n);
  md.domain.x = Box{Eigen::VectorXd::Constant(n, -1.5), Eigen::VectorXd::Constant(n, 1.5)};
  md.domain.u = Box{Eigen::VectorXd::Constant(m, -1.0), Eigen::VectorXd::Constant(m, 1.0)};
  md.domain.udot = Box{Eigen::VectorXd::Constant(m, -1.0), Eigen::VectorXd::Constant(m, 1.0)};
  // The metric: near I (S near -2 (1 - lambda) I = -1.4 I, a margin).
  md.metric.n = n;
  md.metric.kind = kind;
  if (kind == MetricKind::kConstant) {
    md.metric.constant = Eigen::MatrixXd::Identity(n, n);
  } else {
    const int out = kind == MetricKind::kNetwork ? n * (n + 1) / 2 : n * n;
    Eigen::VectorXd bias = Eigen::VectorXd::Zero(out);
    md.metric.n = n;
    for (int k = 0; k < out; ++k) {
      const Metric::FactorEntry e = md.metric.factor_position(k);
      if (e.row == e.col) bias[k] = e.softplus ? std::log(std::expm1(1.0)) : 1.0;  // L_ii = 1
    }
    md.metric.net = small_network(rng, n + m, bias, Activation::kTanh);
    md.metric.eps = 1e-3;
  }
  // The bump in f_k along x_k: a (act(t) - act(t - 2)), t = (x_k - c) / w, whose
  // slope in x_k peaks at about a / w x peak; a makes 2 a / w x peak = 4, so
  // that S_kk is about -1.4 + 4 > 0 at the peak and below 0 a few w away.
  const int k = static_cast<int>(rng() % static_cast<std::uint64_t>(n));
  const double W = md.domain.x.hi[k] - md.domain.x.lo[k], w = rel * W;
  const double c = md.domain.x.lo[k] + (0.1 + 0.8 * u01(rng)) * W;
  const double peak = act == Activation::kTanh ? 1.0 : act == Activation::kSigmoid ? 0.25 : 0.46;
  const double a = 2.0 * w / peak;
  Network& f = md.f.net;
  f.inputs = NetworkInputs::kXU;
  f.input_mean = Eigen::VectorXd::Zero(n + m);
  f.input_std = Eigen::VectorXd::Ones(n + m);
  Layer h{Eigen::MatrixXd::Zero(2, n + m), Eigen::VectorXd(2), act};
  h.weight(0, k) = h.weight(1, k) = 1 / w;
  h.bias[0] = -c / w;
  h.bias[1] = -c / w - 2;
  Layer o{Eigen::MatrixXd::Zero(n, 2), Eigen::VectorXd::Zero(n), Activation::kIdentity};
  o.weight(k, 0) = a;
  o.weight(k, 1) = -a;
  f.layers = {h, o};
  f.output_scale = Eigen::VectorXd::Ones(n);
  f.output_offset = Eigen::VectorXd::Zero(n);
  // The planted point: at the slope's peak along x_k (t = 0, or t = 1 for
  // softplus), elsewhere anywhere.
  const Box dom = md.domain.joint();
  p.z = Eigen::VectorXd(dom.size());
  for (Eigen::Index q = 0; q < p.z.size(); ++q) p.z[q] = dom.lo[q] + (0.05 + 0.9 * u01(rng)) * (dom.hi[q] - dom.lo[q]);
  p.z[k] = c + (act == Activation::kSoftplus ? w : 0.0);
  md.sha256 = "planted";
  return p;
}

// Whether z lies in the certified part of an undecided leaf's cut (as the
// certificate states it: eps_k = (z_k - c_k) / r_k over the forms box).
bool in_certified_cut(const LeafBox& l, const Eigen::VectorXd& z) {
  if (!l.cut || !(l.cut_certified > 0)) return false;
  for (const FormsCut& cut : *l.cut) {
    bool in = true;
    double dot = 0;
    for (std::size_t q = 0; q < cut.h.size(); ++q) {
      const Eigen::Index i = static_cast<Eigen::Index>(q);
      const double c = 0.5 * cut.forms_lo[i] + 0.5 * cut.forms_hi[i];
      const double r = std::max(cut.forms_hi[i] - c, c - cut.forms_lo[i]);
      dot += cut.h[q] * (r > 0 ? (z[i] - c) / r : 0.0);
    }
    for (Eigen::Index i = 0; i < z.size(); ++i) in = in && cut.forms_lo[i] <= z[i] && z[i] <= cut.forms_hi[i];
    if (in && dot <= cut.certified_below + 1e-9) return true;
  }
  return false;
}

}  // namespace

int run_bench(int argc, char** argv) {
  int models = 216, threads = 0;
  std::size_t boxes = 3000;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--models" && i + 1 < argc) models = std::atoi(argv[++i]);
    else if (a == "--boxes" && i + 1 < argc) boxes = static_cast<std::size_t>(std::atol(argv[++i]));
    else if (a == "--threads" && i + 1 < argc) threads = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: bench_soundness [--models N] [--boxes B] [--threads T]\n");
      return 2;
    }
  }
  std::printf("asnde-audit %s planted-violation benchmark: %d models, %zu boxes each, %d threads\n", ASNDE_VERSION,
              models, boxes, threads > 0 ? threads : omp_get_max_threads());
  int failures = 0, not_planted = 0, found_violated = 0, undecided = 0, fully_certified = 0;
  double certified_sum = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < models; ++i) {
    const Planted p = planted(i, 2026);
    const EvalOptions opts;
    const ResidualEnclosure e = enclose_residual(p.model, p.z, p.z, opts);
    if (!(e.r_lower > 0)) {  // the plant did not take: not a test of the verifier
      ++not_planted;
      continue;
    }
    VerifyConfig cfg;
    cfg.max_boxes = boxes;
    cfg.time_limit = 0;
    cfg.threads = threads;
    const VerifyResult res = verify(p.model, box_region(p.model), cfg);
    certified_sum += res.certified_fraction;
    if (res.certified_fraction >= 1) ++fully_certified;
    bool certified = false, violated = false;
    for (const LeafBox& l : res.leaves) {
      bool inside = true;
      for (Eigen::Index q = 0; q < p.z.size(); ++q) inside = inside && l.lo[q] <= p.z[q] && p.z[q] <= l.hi[q];
      if (!inside) continue;
      if (l.verdict == Verdict::kCertified || in_certified_cut(l, p.z)) certified = true;
      if (l.verdict == Verdict::kViolated) violated = true;
    }
    if (certified || res.certified_fraction >= 1) {
      ++failures;
      std::printf("FAIL: %s (n %d, m %d, width %.0e): the planted point r >= %.3g is certified\n",
                  p.model.name.c_str(), p.model.n, p.model.m, p.width, e.r_lower);
    }
    (violated ? found_violated : undecided) += 1;
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int tested = models - not_planted;
  std::printf("planted and tested: %d (the plant's r > 0 not proven at its point: %d, skipped)\n", tested, not_planted);
  std::printf("planted point in a violated leaf: %d; in an undecided one: %d; certified (soundness failures): %d\n",
              found_violated, undecided, failures);
  std::printf("mean certified fraction of the box: %.4f (fully certified: %d); %.1f s\n",
              tested ? certified_sum / tested : 0.0, fully_certified, secs);
  return failures ? 1 : 0;
}
