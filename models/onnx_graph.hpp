#pragma once
// Reading a network given as an ONNX file (asnde-checkpoint/1.1 "onnx"): the
// ModelProto is parsed with Debian's libonnx (protobuf) and compiled into a
// Graph (models/graph.hpp). Built when CMake finds ONNX (ASNDE_WITH_ONNX);
// otherwise load_onnx_graph refuses every file with a message that says so.
//
// Supported (default domain, opset 9 to 20): Gemm, MatMul, Add, Sub, Mul, Div,
// Neg, Tanh, Sigmoid, Softplus, Relu, LeakyRelu, Elu, Exp, Log, Sin, Cos, Sqrt,
// Reciprocal, Pow with a constant exponent; Concat, Slice, Gather, Reshape,
// Flatten, Transpose, Unsqueeze, Squeeze, Expand, Shape, Constant,
// ConstantOfShape, Identity, Cast, Dropout (inference: the identity). Anything
// else is refused with an error that names the node.
#include <memory>
#include <string>

#include "models/graph.hpp"

namespace asnde {

/// True when this build reads ONNX files.
bool onnx_available();

/// Reads the ONNX file `path` and compiles its graph, which must map one input
/// of shape [batch, input_width] (or [input_width]) to one output of
/// output_width elements per sample. `role` names the network in messages
/// ("the vector field", ...). Errors are InputErrors naming the ONNX file and
/// the node. `fuse`: replace the chains of layers by kNetwork steps
/// (Graph::fuse_layers; off only in tests of the generic steps).
std::shared_ptr<const Graph> load_onnx_graph(const std::string& path, Eigen::Index input_width,
                                             Eigen::Index output_width, const std::string& role, bool fuse = true);

}  // namespace asnde
