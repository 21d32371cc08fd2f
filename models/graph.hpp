#pragma once
// A network given as a computation graph (asnde-checkpoint/1.1 "onnx"): the ONNX
// file is compiled once, at load (models/onnx_graph.cpp), into straight-line
// steps over scalar registers, so that one template evaluates it for every
// scalar type of the toolkit: double (evaluation, sampling), Dual (the search's
// gradients), Interval (the interval bounder) and the affine forms (the affine
// bounders). Each step carries forward-mode tangents, as Network::forward does
// for layers, so the graph yields its value and Jacobian in one pass.
//
// Compilation resolves everything that only moves or selects elements (Reshape,
// Slice, Gather, Concat, Transpose, Squeeze, ...): an output element is then
// just the register of an input element, and costs nothing at run time. Shapes
// and index tensors must be known at load (the batch dimension is taken as 1:
// the graph is evaluated one sample at a time). Arithmetic is never folded at
// load: a constant enters as a register and every operation on it runs in the
// scalar type, so that the bounders' outward rounding covers it too. The graph
// is the real-valued function of its operations, with its stored weights read
// exactly; a Cast to a float type is the identity (float32 rounding inside the
// graph is not modelled, as for the layers of a JSON network).
//
// Registers 0 .. input_width - 1 hold the inputs; every step writes fresh
// registers, in order, so a register is written once and read after.
//
// After compilation, fuse_layers replaces each chain of steps that is a
// multilayer perceptron (a linear map of any registers, then linear maps,
// biases and layer activations each reading only the previous one's outputs)
// by one kNetwork step, which the layered passes evaluate (Network::forward:
// for the affine forms, fresh symbols per neuron and second-order terms, much
// tighter than the generic steps' remainders). A graph that is one such chain
// reading its input becomes the layers themselves (layers_of_graph).
#include <Eigen/Dense>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "models/activation.hpp"

namespace asnde {

struct Network;

struct GraphStep {
  enum class Kind {
    kLinear,  ///< out = W * [regs a] + bias (W count x a.size(), doubles)
    kScale,   ///< out_i = a_i * s_i + t_i, or a_i / s_i + t_i when divide
    kAdd,     ///< out_i = a_i + b_i
    kSub,     ///< out_i = a_i - b_i
    kMul,     ///< out_i = a_i * b_i
    kDot,     ///< out_i = sum_{k < len} a_{i len + k} * b_{i len + k}
    kUnary,   ///< out_i = g(a_i), g the activation act with parameter param
    kNetwork, ///< out = net([regs a]): a chain of linear layers and activations (fuse_layers)
  };
  Kind kind = Kind::kScale;
  int out = 0;    ///< the first of the `count` registers written
  int count = 0;
  std::vector<int> a, b;
  Eigen::MatrixXd weight;
  Eigen::VectorXd bias;
  std::vector<double> s, t;
  bool divide = false;
  int len = 0;
  Activation act = Activation::kIdentity;
  double param = 1.0;
  std::shared_ptr<const Network> net;
};

class Graph {
 public:
  std::string file;    ///< the ONNX file as the checkpoint names it, resolved
  std::string sha256;  ///< of the ONNX file's bytes
  Eigen::Index input_width = 0, output_width = 0;
  int registers = 0;
  std::vector<std::pair<int, double>> constants;  ///< registers holding constants
  std::vector<GraphStep> steps;
  std::vector<int> outputs;            ///< the output's registers, in order
  std::map<std::string, int> op_counts;  ///< ONNX op type -> nodes (for reports)
  int opset = 0;

  /// Replaces the chains of linear layers and activations by kNetwork steps.
  void fuse_layers();

  /// y(v) and dY = dy/dv * dV for the tangent columns dV (in x p), as Network::forward.
  template <class T>
  void forward(const Eigen::Matrix<T, Eigen::Dynamic, 1>& v, const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>& dv,
               Eigen::Matrix<T, Eigen::Dynamic, 1>& y, Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>& dy) const;
};

}  // namespace asnde
