// Networks given as ONNX graphs (models/graph.hpp, models/onnx_graph.hpp), on the
// checkpoints of tests/data/onnx (made by tests/onnx_crosscheck.py --write from
// PyTorch modules: an analytic pendulum with a learned residual, a closed loop,
// MatMul / Reshape / Transpose / ELU / LeakyReLU / ReLU graphs, ONNX metrics).
// Values against PyTorch are onnx_crosscheck.py's; here:
//  * the interval and affine enclosures of each graph's value and Jacobian hold
//    the long double evaluation at sampled points of the box, at zero tolerance;
//  * the residual's proven bounds (interval, affine, long forms) hold at
//    sampled points of random boxes of the domain;
//  * the search's dual numbers give the forward-mode tangents;
//  * the compiled steps are what the graphs hold (the op counts).
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "models/dual.hpp"
#include "models/network_impl.hpp"
#include "models/onnx_graph.hpp"
#include "models/residual.hpp"
#include "tests/bound_checks.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/box_bounds.hpp"
#include "verify/network_bounds.hpp"

namespace asnde {
namespace {

const std::string kDir = std::string(ASNDE_TEST_DATA_DIR) + "/onnx/";
const char* const kModels[] = {"pendulum", "pendulum-closed", "mixed", "mixed-identity"};

// The networks of a model read from ONNX files, each evaluated as its graph
// (also those that load as the layers they equal), with its chains of layers
// fused (kNetwork steps) and, compiled again, as generic steps only.
std::vector<std::pair<Network, std::string>> graphs_of(const Model& m) {
  std::vector<std::pair<Network, std::string>> r;
  auto add = [&](const Network& net, const char* role) {
    if (!net.onnx) return;
    Network g = net;
    g.layers.clear();
    g.graph = g.onnx;
    r.emplace_back(g, role);
    g.graph = load_onnx_graph(net.onnx->file, net.onnx->input_width, net.onnx->output_width, role, false);
    r.emplace_back(std::move(g), std::string(role) + " unfused");
  };
  add(m.f.net, "f");
  add(m.metric.net, "metric");
  add(m.controller, "controller");
  return r;
}

bool holds(const Interval& e, long double v) { return v >= e.lo() && v <= e.hi(); }

TEST(Graph, EnclosuresHoldTheLongDoubleValues) {
  if (!onnx_available()) GTEST_SKIP() << "built without ONNX";
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(0, 1);
  long checked = 0;
  for (const char* name : kModels) {
    const Model model = load_checkpoint(kDir + name + ".json");
    for (const auto& [graph_net, role] : graphs_of(model)) {
      const Network* net = &graph_net;
      const Eigen::Index k = net->input_width();
      for (double frac : {1e-7, 1e-3, 0.05, 0.4}) {
        for (int b = 0; b < 6; ++b) {
          Eigen::VectorXd lo(k), hi(k);
          for (Eigen::Index i = 0; i < k; ++i) {
            const double c = -1 + 2 * unit(rng);
            lo[i] = c - frac * unit(rng);
            hi[i] = c + frac * unit(rng);
          }
          const NetworkEnclosure I = enclose_network(*net, lo, hi);
          Vec<Affine> v(k);
          Mat<Affine> dv(k, k);
          for (Eigen::Index i = 0; i < k; ++i) {
            v[i] = Affine::symbol(lo[i], hi[i], static_cast<int>(i));
            for (Eigen::Index j = 0; j < k; ++j) dv(i, j) = Affine(i == j ? 1.0 : 0.0);
          }
          Vec<Affine> ya;
          Mat<Affine> Ja;
          net->forward<Affine>(v, dv, ya, Ja);
          for (int s = 0; s < 12; ++s) {
            Vec<long double> z(k);
            for (Eigen::Index i = 0; i < k; ++i) {
              const double t = s == 0 ? lo[i] : s == 1 ? hi[i] : lo[i] + (hi[i] - lo[i]) * unit(rng);
              z[i] = t;
            }
            Vec<long double> y;
            Mat<long double> J;
            net->graph->forward<long double>(z, Mat<long double>::Identity(k, k), y, J);
            const std::string where = std::string(name) + " " + role + " frac " + std::to_string(frac);
            for (Eigen::Index o = 0; o < y.size(); ++o) {
              EXPECT_TRUE(holds(I.value[o], y[o])) << where << " value " << o;
              EXPECT_TRUE(holds(ya[o].range(), y[o])) << where << " affine value " << o;
              for (Eigen::Index j = 0; j < k; ++j) {
                EXPECT_TRUE(holds(I.jacobian(o, j), J(o, j))) << where << " J " << o << "," << j;
                EXPECT_TRUE(holds(Ja(o, j).range(), J(o, j))) << where << " affine J " << o << "," << j;
              }
              ++checked;
            }
          }
        }
      }
    }
  }
  EXPECT_GT(checked, 5000);
}

TEST(Graph, ResidualBoundsHoldAtSampledPoints) {
  if (!onnx_available()) GTEST_SKIP() << "built without ONNX";
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> unit(0, 1);
  for (const char* name : kModels) {
    const Model model = load_checkpoint(kDir + name + ".json");
    const ResidualEvaluator eval(model);
    const Box dom = model.domain.joint();
    int finite = 0;
    for (double frac : {1e-5, 1e-2, 0.1}) {
      for (int b = 0; b < 4; ++b) {
        Eigen::VectorXd c(dom.lo.size());
        for (Eigen::Index i = 0; i < c.size(); ++i) c[i] = dom.lo[i] + unit(rng) * (dom.hi[i] - dom.lo[i]);
        const Eigen::VectorXd lo = (c - frac * dom.width()).cwiseMax(dom.lo);
        const Eigen::VectorXd hi = (c + frac * dom.width()).cwiseMin(dom.hi);
        const BoxBounds bi = interval_box_bounds(model, lo, hi);
        const BoxBounds ba = affine_box_bounds(model, lo, hi);
        const BoxBounds bl = long_affine_box_bounds(model, lo, hi);
        finite += std::isfinite(ba.r_upper) && std::isfinite(bi.r_upper);
        for (int s = 0; s < 10; ++s) {
          Eigen::VectorXd z(lo.size());
          for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = lo[i] + unit(rng) * (hi[i] - lo[i]);
          const PointDetail d = eval.detail(z.data());
          const PointSummary ps = eval.summarize(d);
          const std::string where = std::string(name) + " frac " + std::to_string(frac);
          testing::expect_bounds_hold_at(d, ps, bi, where + " interval");
          testing::expect_bounds_hold_at(d, ps, ba, where + " affine");
          testing::expect_bounds_hold_at(d, ps, bl, where + " long");
        }
        // On a small box the bound is close to the sampled value.
        if (frac == 1e-5) {
          const PointSummary pc = eval.summarize(eval.detail(c.data()));
          EXPECT_LT(bl.r_upper - pc.r, 1e-2 * (1 + std::fabs(pc.r))) << name;
        }
      }
    }
    EXPECT_GE(finite, 8) << name << ": the bounds are finite on small boxes";
  }
}

TEST(Graph, DualNumbersGiveTheTangents) {
  if (!onnx_available()) GTEST_SKIP() << "built without ONNX";
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(-1, 1);
  for (const char* name : kModels) {
    const Model model = load_checkpoint(kDir + name + ".json");
    for (const auto& [graph_net, role] : graphs_of(model)) {
      const Network* net = &graph_net;
      const Eigen::Index k = net->input_width();
      Eigen::VectorXd v(k);
      for (Eigen::Index i = 0; i < k; ++i) v[i] = unit(rng);
      Eigen::VectorXd y;
      Eigen::MatrixXd J;
      net->value_and_jacobian<double>(v, y, J);
      for (Eigen::Index j = 0; j < k; ++j) {
        Vec<Dual> vd(k);
        for (Eigen::Index i = 0; i < k; ++i) vd[i] = Dual(v[i], i == j ? 1.0 : 0.0);
        const Vec<Dual> yd = net->value<Dual>(vd);
        for (Eigen::Index o = 0; o < y.size(); ++o) {
          // (Eigen sums a double product in another order than a Dual one.)
          EXPECT_NEAR(yd[o].a, y[o], 1e-14 * (1 + std::fabs(y[o]))) << name << " " << role;
          EXPECT_NEAR(yd[o].d, J(o, j), 1e-12 * (1 + std::fabs(J(o, j)))) << name << " " << role;
        }
      }
      // And the tangents against central differences.
      const double h = 1e-6;
      for (Eigen::Index j = 0; j < k; ++j) {
        Eigen::VectorXd a = v, b = v;
        a[j] += h;
        b[j] -= h;
        const Eigen::VectorXd fd = (net->value<double>(a) - net->value<double>(b)) / (2 * h);
        for (Eigen::Index o = 0; o < y.size(); ++o)
          EXPECT_NEAR(fd[o], J(o, j), 1e-6 * (1 + std::fabs(J(o, j)))) << name << " " << role << " d/dv" << j;
      }
    }
  }
}

// A chain of linear layers and activations loads as the layers it equals (the
// layered passes are tighter); its values are the graph's.
TEST(Graph, PlainChainsLoadAsLayers) {
  if (!onnx_available()) GTEST_SKIP() << "built without ONNX";
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> unit(-1, 1);
  int chains = 0;
  for (const char* name : kModels) {
    const Model model = load_checkpoint(kDir + name + ".json");
    for (const Network* net : {&model.f.net, &model.metric.net, &model.controller}) {
      if (!net->onnx) continue;
      EXPECT_NE(net->layers.empty(), net->graph == nullptr) << name;
      if (net->graph) continue;
      ++chains;
      Network g = *net;
      g.layers.clear();
      g.graph = g.onnx;
      for (int s = 0; s < 20; ++s) {
        Eigen::VectorXd v(net->input_width());
        for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = 2 * unit(rng);
        Eigen::VectorXd y1, y2;
        Eigen::MatrixXd J1, J2;
        net->value_and_jacobian<double>(v, y1, J1);
        g.value_and_jacobian<double>(v, y2, J2);
        EXPECT_LT((y1 - y2).cwiseAbs().maxCoeff(), 1e-13 * (1 + y2.cwiseAbs().maxCoeff())) << name;
        EXPECT_LT((J1 - J2).cwiseAbs().maxCoeff(), 1e-13 * (1 + J2.cwiseAbs().maxCoeff())) << name;
      }
    }
  }
  // The metrics and the controller of tests/data/onnx are nn.Sequential chains;
  // the vector fields (an analytic plant, a MatMul / Reshape graph) are not.
  EXPECT_EQ(chains, 4);
  EXPECT_TRUE(load_checkpoint(kDir + "pendulum.json").f.net.is_graph());
}

TEST(Graph, CompilesTheOperatorsTheGraphsHold) {
  if (!onnx_available()) GTEST_SKIP() << "built without ONNX";
  const Model p = load_checkpoint(kDir + "pendulum.json");
  const Graph& g = *p.f.net.graph;
  EXPECT_EQ(g.input_width, 3);
  EXPECT_EQ(g.output_width, 2);
  EXPECT_EQ(g.opset, 13);
  for (const char* op : {"Sin", "Cos", "Div", "Pow", "Sqrt", "Exp", "Log", "Gemm", "Tanh", "Slice", "Concat"})
    EXPECT_GE(g.op_counts.count(op), 1u) << op;
  const Model mx = load_checkpoint(kDir + "mixed.json");
  for (const char* op : {"MatMul", "Reshape", "Transpose", "Flatten", "Elu", "LeakyRelu", "Softplus", "Relu", "Gather",
                         "Squeeze", "Unsqueeze"})
    EXPECT_GE(mx.f.net.graph->op_counts.count(op), 1u) << op;
  // Index operations cost no steps: every step computes. The chains are fused:
  // MatMul + Sigmoid, then the body's nine layers (after the Transpose).
  int networks = 0;
  for (const GraphStep& s : mx.f.net.graph->steps) {
    EXPECT_GT(s.count, 0);
    if (s.kind == GraphStep::Kind::kNetwork) {
      ++networks;
      EXPECT_TRUE(s.net->layers.size() == 1 || s.net->layers.size() == 5) << s.net->layers.size();
    }
  }
  EXPECT_EQ(networks, 2);
  // The model's identity covers the graphs: it is not the JSON file's digest.
  EXPECT_EQ(p.sha256.size(), 64u);
  EXPECT_TRUE(p.closed_loop() == false);
  EXPECT_TRUE(load_checkpoint(kDir + "pendulum-closed.json").closed_loop());
}

}  // namespace
}  // namespace asnde
