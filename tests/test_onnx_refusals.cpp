// ONNX graphs whose shapes or attributes are out of range (models/onnx_graph.cpp),
// built here as ModelProtos: each is refused with an InputError that names the
// file and the node, and none reaches arithmetic that overflows (the sanitizer
// build runs these; fuzz_onnx found the first, a Reshape to [2, 2^62]).
#include <gtest/gtest.h>
#include <onnx/onnx_pb.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "models/error.hpp"
#include "models/onnx_graph.hpp"

namespace asnde {
namespace {

constexpr std::int64_t k2p62 = std::int64_t{1} << 62;

// A graph of one input "x" of shape [1, 2], the constant int64 tensors
// `consts` (name, values) and the nodes `nodes`, whose last output is "y".
struct GraphSpec {
  std::vector<std::pair<std::string, std::vector<std::int64_t>>> consts;
  std::vector<onnx::NodeProto> nodes;
};

onnx::NodeProto node(const std::string& op, std::vector<std::string> in, const std::string& out) {
  onnx::NodeProto n;
  n.set_op_type(op);
  n.set_name(op + "_node");
  for (const auto& i : in) n.add_input(i);
  n.add_output(out);
  return n;
}

void int_attr(onnx::NodeProto& n, const std::string& name, std::int64_t v) {
  auto* a = n.add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INT);
  a->set_i(v);
}

void ints_attr(onnx::NodeProto& n, const std::string& name, const std::vector<std::int64_t>& v) {
  auto* a = n.add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INTS);
  for (std::int64_t x : v) a->add_ints(x);
}

std::string write(const GraphSpec& spec, const std::string& name, int opset = 13) {
  onnx::ModelProto m;
  m.set_ir_version(8);
  auto* os = m.add_opset_import();
  os->set_domain("");
  os->set_version(opset);
  auto* g = m.mutable_graph();
  g->set_name("refusal");
  auto* in = g->add_input();
  in->set_name("x");
  auto* tt = in->mutable_type()->mutable_tensor_type();
  tt->set_elem_type(onnx::TensorProto::FLOAT);
  tt->mutable_shape()->add_dim()->set_dim_value(1);
  tt->mutable_shape()->add_dim()->set_dim_value(2);
  for (const auto& [cname, values] : spec.consts) {
    auto* t = g->add_initializer();
    t->set_name(cname);
    t->set_data_type(onnx::TensorProto::INT64);
    t->add_dims(static_cast<std::int64_t>(values.size()));
    for (std::int64_t v : values) t->add_int64_data(v);
  }
  for (const auto& n : spec.nodes) *g->add_node() = n;
  g->add_output()->set_name("y");
  const std::string path = (std::filesystem::temp_directory_path() / ("asnde-refusal-" + name + ".onnx")).string();
  std::ofstream f(path, std::ios::binary);
  m.SerializeToOstream(&f);
  return path;
}

// Loads the graph and returns the InputError's place and problem ("" if it
// loaded).
std::string refusal(const std::string& path) {
  try {
    (void)load_onnx_graph(path, 2, 2, "the vector field");
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    return e.where() + ": " + e.problem();
  }
  return {};
}

TEST(OnnxRefusals, AReshapeWhoseDimensionsOverflowIsRefused) {
  GraphSpec s;
  s.consts = {{"shape", {2, k2p62}}};
  s.nodes = {node("Reshape", {"x", "shape"}, "y")};
  const std::string r = refusal(write(s, "reshape"));
  EXPECT_NE(r.find("graph node 0 'Reshape_node'"), std::string::npos) << r;
  EXPECT_NE(r.find("too large"), std::string::npos) << r;
  // The product overflows only at the third dimension.
  s.consts = {{"shape", {1024, 1024, k2p62}}};
  EXPECT_NE(refusal(write(s, "reshape3")).find("too large"), std::string::npos);
}

TEST(OnnxRefusals, AZeroDimensionDoesNotLetTheOthersGrowWithoutBound) {
  // [0, 2^40, 2^40] has no elements, but its strides overflow; a Transpose of
  // it computes them. The shape is refused where it is made.
  GraphSpec s;
  s.consts = {{"dims", {0, std::int64_t{1} << 40, std::int64_t{1} << 40}}};
  onnx::NodeProto t = node("Transpose", {"z"}, "y");
  ints_attr(t, "perm", {1, 2, 0});
  s.nodes = {node("ConstantOfShape", {"dims"}, "z"), t};
  EXPECT_NE(refusal(write(s, "zero")).find("elements"), std::string::npos);
  // A shape with a zero and small dimensions is still accepted where it is made
  // (the graph is refused later, for its output's width).
  s.consts = {{"dims", {0, 3, 4}}};
  EXPECT_EQ(refusal(write(s, "zero-small")).find("elements"), std::string::npos);
}

TEST(OnnxRefusals, ExtremeIntegerAttributesAreClampedNotOverflowed) {
  // Opset 9's Slice takes starts and ends as attributes: INT64_MIN and INT64_MAX
  // (an exporter's "from the start" and "to the end") select the whole axis.
  GraphSpec s;
  onnx::NodeProto sl = node("Slice", {"x"}, "y");
  ints_attr(sl, "starts", {INT64_MIN});
  ints_attr(sl, "ends", {INT64_MAX});
  ints_attr(sl, "axes", {1});
  s.nodes = {sl};
  EXPECT_EQ(refusal(write(s, "slice9", 9)), "");
  // Opset 13's Slice with steps near the int64 limits: one element each way.
  s.consts = {{"starts", {0}}, {"ends", {INT64_MAX}}, {"axes", {1}}, {"steps", {INT64_MAX}}};
  s.nodes = {node("Slice", {"x", "starts", "ends", "axes", "steps"}, "z"), node("Concat", {"z", "z"}, "y")};
  int_attr(s.nodes[1], "axis", 1);
  EXPECT_EQ(refusal(write(s, "slice13")), "");
  s.consts = {{"starts", {-1}}, {"ends", {INT64_MIN}}, {"axes", {1}}, {"steps", {INT64_MIN}}};
  EXPECT_EQ(refusal(write(s, "slice13neg")), "");
  // An axis attribute of INT64_MIN is an axis outside the tensor, not a wrap.
  GraphSpec c;
  c.nodes = {node("Concat", {"x", "x"}, "y")};
  int_attr(c.nodes[0], "axis", INT64_MIN);
  EXPECT_NE(refusal(write(c, "concat-axis")).find("outside"), std::string::npos);
}

}  // namespace
}  // namespace asnde
