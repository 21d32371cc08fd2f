// load_onnx_graph for builds without ONNX (ASNDE_WITH_ONNX off or libonnx-dev
// missing): every ONNX network is refused, naming the file.
#include "models/error.hpp"
#include "models/onnx_graph.hpp"

namespace asnde {

bool onnx_available() { return false; }

std::shared_ptr<const Graph> load_onnx_graph(const std::string& path, Eigen::Index, Eigen::Index,
                                             const std::string&, bool) {
  throw InputError(path, "", "this build of asnde-audit reads no ONNX files (it was built without libonnx-dev)",
                   "install libonnx-dev and libprotobuf-dev (scripts/setup-debian.sh) and rebuild, or export the "
                   "network as layers");
}

}  // namespace asnde
