#pragma once
// A multilayer perceptron of the checkpoint contract and its forward-mode
// derivative.
//
//   z_0 = (v - mean) / std                          (input standardization)
//   z_l = act_l(W_l z_{l-1} + b_l),  l = 1..L
//   y   = offset + scale * z_L                      (output scale and offset)
//
// Forward mode carries tangents as matrix columns: with dZ_0 = diag(1/std) dV,
//   dZ_l = diag(act_l'(W_l z_{l-1} + b_l)) W_l dZ_{l-1},  dY = diag(scale) dZ_L,
// so each layer costs one matrix-matrix product per block of directions. With
// dV = I the result is the full Jacobian dy/dv (out x in).
#include <Eigen/Dense>

#include <memory>
#include <optional>
#include <vector>

#include "models/activation.hpp"
#include "models/graph.hpp"

namespace asnde {

template <class T>
using Vec = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <class T>
using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;

/// What a network reads: x alone, or the concatenation [x; u].
enum class NetworkInputs { kX, kXU };

struct Layer {
  Eigen::MatrixXd weight;  ///< out x in, as PyTorch's nn.Linear.weight
  Eigen::VectorXd bias;    ///< out
  Activation activation = Activation::kIdentity;
  /// The activation's parameter (softplus beta, leaky_relu negative_slope, elu
  /// alpha; activation_parameter_name), its default when the file has none.
  double activation_param = 1.0;
};

struct Network {
  NetworkInputs inputs = NetworkInputs::kXU;
  Eigen::VectorXd input_mean, input_std;       ///< width of the inputs
  std::vector<Layer> layers;                   ///< empty: the network is absent (contributes zero)
  Eigen::VectorXd output_scale, output_offset; ///< width of the output
  /// The network as an ONNX graph (asnde-checkpoint/1.1 "onnx") instead of
  /// layers: then the graph is the whole map (no layers; the standardization is
  /// the identity, kept only for the widths).
  std::shared_ptr<const Graph> graph;
  /// The ONNX file's graph, whichever way it is evaluated: as `graph`, or as the
  /// layers it equals when it is a plain chain of linear layers and activations
  /// (layers_of_graph; the layered passes are tighter and faster). The model's
  /// identity (model_sha256) and the reports name it.
  std::shared_ptr<const Graph> onnx;

  bool empty() const { return layers.empty() && !graph; }
  bool is_graph() const { return graph != nullptr; }
  Eigen::Index input_width() const { return input_mean.size(); }
  Eigen::Index output_width() const {
    if (graph) return graph->output_width;
    return layers.empty() ? 0 : layers.back().weight.rows();
  }
  bool reads_u() const { return inputs == NetworkInputs::kXU; }

  /// y(v) and dY = dy/dv * dV for the tangent columns dV (in x p).
  template <class T>
  void forward(const Vec<T>& v, const Mat<T>& dv, Vec<T>& y, Mat<T>& dy) const;

  /// y(v) alone.
  template <class T>
  Vec<T> value(const Vec<T>& v) const;

  /// y(v) and the full Jacobian dy/dv (out x in).
  template <class T>
  void value_and_jacobian(const Vec<T>& v, Vec<T>& y, Mat<T>& jac) const;
};

/// The layers a graph equals when it is a chain of linear maps (Gemm, MatMul,
/// with or without a bias) each optionally followed by one of the layer
/// activations (tanh, sigmoid, softplus, relu, leaky_relu, elu), reading the
/// graph's input and giving its output: the same real function. nullopt for
/// any other graph.
std::optional<std::vector<Layer>> layers_of_graph(const Graph& g);

/// The input vector a network reads at (x, u): x, or [x; u].
template <class T>
Vec<T> network_input(const Network& net, const Vec<T>& x, const Vec<T>& u);

}  // namespace asnde
