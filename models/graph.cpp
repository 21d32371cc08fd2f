#include "models/network.hpp"

namespace asnde {

// Walks the steps keeping the registers of the current layer's output: a
// kLinear that reads exactly them starts a layer; a kScale with unit factors
// right after it is the layer's bias; a kUnary right after that, reading the
// same registers in order, is its activation. Anything else is not a chain.
std::optional<std::vector<Layer>> layers_of_graph(const Graph& g) {
  std::vector<Layer> layers;
  std::vector<int> current(static_cast<std::size_t>(g.input_width));
  for (std::size_t i = 0; i < current.size(); ++i) current[i] = static_cast<int>(i);
  auto outputs_of = [](const GraphStep& s) {
    std::vector<int> r(static_cast<std::size_t>(s.count));
    for (int i = 0; i < s.count; ++i) r[static_cast<std::size_t>(i)] = s.out + i;
    return r;
  };
  enum class Last { kNone, kLinear, kBias, kActivation } last = Last::kNone;
  for (const GraphStep& s : g.steps) {
    if (s.a != current) return std::nullopt;
    switch (s.kind) {
      case GraphStep::Kind::kLinear: {
        Layer l;
        l.weight = s.weight;
        l.bias = s.bias;
        layers.push_back(std::move(l));
        last = Last::kLinear;
        break;
      }
      case GraphStep::Kind::kScale: {
        if (last != Last::kLinear || s.divide) return std::nullopt;
        for (double k : s.s)
          if (k != 1) return std::nullopt;
        Layer& l = layers.back();
        for (int i = 0; i < s.count; ++i) {
          // The graph adds t to W v (+ a bias that is zero from a MatMul or Gemm):
          // the same real number only when the layer had no bias yet.
          if (l.bias[i] != 0) return std::nullopt;
          l.bias[i] = s.t[static_cast<std::size_t>(i)];
        }
        last = Last::kBias;
        break;
      }
      case GraphStep::Kind::kUnary: {
        if (last != Last::kLinear && last != Last::kBias) return std::nullopt;
        switch (s.act) {
          case Activation::kTanh:
          case Activation::kSigmoid:
          case Activation::kSoftplus:
          case Activation::kRelu:
          case Activation::kLeakyRelu:
          case Activation::kElu:
            break;
          default:
            return std::nullopt;  // exp, log, sin, cos, pow: graph-only functions
        }
        layers.back().activation = s.act;
        layers.back().activation_param = s.param;
        last = Last::kActivation;
        break;
      }
      default:
        return std::nullopt;
    }
    current = outputs_of(s);
  }
  if (layers.empty() || g.outputs != current || !g.constants.empty()) return std::nullopt;
  return layers;
}

}  // namespace asnde
