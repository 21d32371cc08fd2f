// The ONNX reader and compiler (models/onnx_graph.hpp) on arbitrary bytes: the
// first two bytes choose the network's input and output widths (1 to 16), the
// rest is the .onnx file. A graph that compiles is evaluated at a point (double)
// and over a box (the interval bounder's enclosure), as the verifier would.
#include "models/network.hpp"
#include "models/onnx_graph.hpp"
#include "tests/fuzz/fuzz_common.hpp"
#include "verify/network_bounds.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2 || !asnde::onnx_available()) return 0;
  const Eigen::Index in = 1 + data[0] % 16, out = 1 + data[1] % 16;
  const std::string path = asnde::fuzz::write_input(data + 2, size - 2, ".onnx");
  asnde::fuzz::expect_clean([&] {
    asnde::Network net;
    net.onnx = net.graph = asnde::load_onnx_graph(path, in, out, "the fuzzed network");
    net.input_mean = Eigen::VectorXd::Zero(in);
    net.input_std = Eigen::VectorXd::Ones(in);
    net.output_scale = Eigen::VectorXd::Ones(out);
    net.output_offset = Eigen::VectorXd::Zero(out);
    Eigen::VectorXd v = Eigen::VectorXd::LinSpaced(in, -0.5, 0.5), y;
    Eigen::MatrixXd J;
    net.value_and_jacobian<double>(v, y, J);
    (void)asnde::enclose_network(net, v.array() - 0.25, v.array() + 0.25);
  });
  return 0;
}
