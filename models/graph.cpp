#include <algorithm>

#include "models/network.hpp"

namespace asnde {

namespace {

std::vector<int> outputs_of(const GraphStep& s) {
  std::vector<int> r(static_cast<std::size_t>(s.count));
  for (int i = 0; i < s.count; ++i) r[static_cast<std::size_t>(i)] = s.out + i;
  return r;
}

bool layer_activation(Activation a) {
  switch (a) {
    case Activation::kTanh:
    case Activation::kSigmoid:
    case Activation::kSoftplus:
    case Activation::kRelu:
    case Activation::kLeakyRelu:
    case Activation::kElu:
      return true;
    default:
      return false;  // exp, log, sin, cos, pow: graph-only functions
  }
}

}  // namespace

// A chain starts at a kLinear (reading any registers). It goes on while the next
// step reads exactly the current outputs, in order, and nothing else reads
// them: a kScale with unit factors right after a kLinear is its bias (the
// kLinear's own bias is zero: matmul makes it so), a kUnary with a layer
// activation after that is its activation, a kLinear starts the next layer.
// A chain with at least one activation becomes a kNetwork step.
void Graph::fuse_layers() {
  std::vector<int> uses(static_cast<std::size_t>(registers), 0);
  for (const GraphStep& s : steps) {
    for (int r : s.a) ++uses[static_cast<std::size_t>(r)];
    for (int r : s.b) ++uses[static_cast<std::size_t>(r)];
  }
  for (int r : outputs) ++uses[static_cast<std::size_t>(r)];

  std::vector<GraphStep> fused;
  std::size_t i = 0;
  while (i < steps.size()) {
    const GraphStep& first = steps[i];
    if (first.kind != GraphStep::Kind::kLinear) {
      fused.push_back(first);
      ++i;
      continue;
    }
    std::vector<Layer> layers(1);
    layers[0].weight = first.weight;
    layers[0].bias = first.bias;
    enum class Last { kLinear, kBias, kActivation } last = Last::kLinear;
    std::vector<int> current = outputs_of(first);
    std::size_t j = i + 1, end = i + 1;  // steps [i, end) form the chain
    bool nonlinear = false;
    for (; j < steps.size(); ++j) {
      const GraphStep& t = steps[j];
      if (t.a != current) break;
      if (std::any_of(current.begin(), current.end(), [&](int r) { return uses[static_cast<std::size_t>(r)] != 1; }))
        break;
      Layer& l = layers.back();
      if (t.kind == GraphStep::Kind::kScale && last == Last::kLinear && !t.divide &&
          std::all_of(t.s.begin(), t.s.end(), [](double k) { return k == 1; }) && (l.bias.array() == 0).all()) {
        for (int q = 0; q < t.count; ++q) l.bias[q] = t.t[static_cast<std::size_t>(q)];
        last = Last::kBias;
      } else if (t.kind == GraphStep::Kind::kUnary && last != Last::kActivation && layer_activation(t.act)) {
        l.activation = t.act;
        l.activation_param = t.param;
        last = Last::kActivation;
        nonlinear = true;
      } else if (t.kind == GraphStep::Kind::kLinear) {
        Layer next;
        next.weight = t.weight;
        next.bias = t.bias;
        layers.push_back(std::move(next));
        last = Last::kLinear;
      } else {
        break;
      }
      current = outputs_of(t);
      end = j + 1;
    }
    if (!nonlinear) {
      fused.push_back(first);
      ++i;
      continue;
    }
    const std::size_t stop = end;
    auto net = std::make_shared<Network>();
    const Eigen::Index k = static_cast<Eigen::Index>(first.a.size());
    const GraphStep& tail = steps[stop - 1];
    net->input_mean = Eigen::VectorXd::Zero(k);
    net->input_std = Eigen::VectorXd::Ones(k);
    net->output_scale = Eigen::VectorXd::Ones(tail.count);
    net->output_offset = Eigen::VectorXd::Zero(tail.count);
    net->layers = std::move(layers);
    GraphStep s;
    s.kind = GraphStep::Kind::kNetwork;
    s.a = first.a;
    s.out = tail.out;
    s.count = tail.count;
    s.net = std::move(net);
    fused.push_back(std::move(s));
    i = stop;
  }
  steps = std::move(fused);
}

std::optional<std::vector<Layer>> layers_of_graph(const Graph& g) {
  if (g.steps.size() != 1 || g.steps[0].kind != GraphStep::Kind::kNetwork || !g.constants.empty()) return std::nullopt;
  const GraphStep& s = g.steps[0];
  std::vector<int> inputs(static_cast<std::size_t>(g.input_width));
  for (std::size_t i = 0; i < inputs.size(); ++i) inputs[i] = static_cast<int>(i);
  if (s.a != inputs || g.outputs != outputs_of(s)) return std::nullopt;
  return s.net->layers;
}

}  // namespace asnde
