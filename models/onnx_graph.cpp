// Compiling an ONNX graph into a Graph (models/onnx_graph.hpp).
#include "models/onnx_graph.hpp"

#include <onnx/onnx_pb.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "models/error.hpp"
#include "models/sha256.hpp"

namespace asnde {

bool onnx_available() { return true; }

namespace {

using Shape = std::vector<std::int64_t>;

// Guards against graphs that would not fit a verifier anyway (and against files
// that claim huge shapes): elements per tensor and registers in all.
constexpr std::int64_t kMaxElements = std::int64_t{1} << 20;
constexpr std::int64_t kMaxRegisters = std::int64_t{1} << 22;
// Elements of all the tensors compilation holds, and multiply-adds of a matrix
// product (each is a stored weight or operand pair): bounds on the loader's
// memory, whatever the file claims.
constexpr std::int64_t kMaxTotalElements = std::int64_t{1} << 24;
constexpr std::int64_t kMaxProductTerms = std::int64_t{1} << 24;
constexpr std::size_t kMaxFileBytes = std::size_t{1} << 30;

std::string shape_text(const Shape& s) {
  std::string r = "[";
  for (std::size_t i = 0; i < s.size(); ++i) r += (i ? ", " : "") + std::to_string(s[i]);
  return r + "]";
}

// A tensor during compilation: its values when they are known at load (the
// initializers, Constant, Shape, and what index operations make of them), or
// one register per element.
struct Tensor {
  Shape shape;
  bool known = false;
  bool integer = false;  // an integer tensor (shapes, indices): known only
  std::vector<double> values;
  std::vector<int> regs;
};

class Compiler {
 public:
  Compiler(std::string file, Graph& g) : file_(std::move(file)), g_(g) {}

  void run(const onnx::ModelProto& model, Eigen::Index in_width, Eigen::Index out_width, const std::string& role,
           bool fuse);

 private:
  std::string file_;
  Graph& g_;
  std::map<std::string, Tensor> tensors_;
  std::map<std::uint64_t, int> const_regs_;
  std::int64_t held_ = 0;  // elements of the tensors in tensors_
  std::string where_ = "the model";

  [[noreturn]] void fail(const std::string& problem, const std::string& fix = {}) const {
    throw InputError(file_, where_, problem, fix);
  }

  // The number of elements of s; kMaxElements + 1 where the product of its
  // dimensions, zeros counted as 1, exceeds kMaxElements. Counting zeros as 1
  // keeps every partial product of an accepted shape (strides, outer and inner
  // sizes, in any order of the axes) below kMaxElements: a zero dimension does
  // not let the others grow without bound.
  static std::int64_t count(const Shape& s) {
    std::int64_t n = 1, span = 1;
    for (std::int64_t d : s) {
      if (d < 0) return -1;
      const std::int64_t e = std::max<std::int64_t>(d, 1);
      if (span > kMaxElements / e) return kMaxElements + 1;
      span *= e;
      n *= d;
    }
    return n;
  }
  std::int64_t checked_count(const Shape& s) const {
    const std::int64_t n = count(s);
    if (n < 0) fail("a tensor of shape " + shape_text(s) + " has a negative dimension");
    if (n > kMaxElements)
      fail("a tensor of shape " + shape_text(s) + " has more than " + std::to_string(kMaxElements) + " elements",
           "the verifier evaluates the graph one sample at a time; a network this large is beyond it");
    return n;
  }

  int fresh(std::int64_t k) {
    if (g_.registers + k > kMaxRegisters)
      fail("the graph needs more than " + std::to_string(kMaxRegisters) + " scalar registers",
           "a network this large is beyond the verifier");
    const int first = g_.registers;
    g_.registers += static_cast<int>(k);
    return first;
  }
  int const_reg(double v) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    auto it = const_regs_.find(bits);
    if (it != const_regs_.end()) return it->second;
    const int r = fresh(1);
    g_.constants.emplace_back(r, v);
    const_regs_.emplace(bits, r);
    return r;
  }
  int reg(const Tensor& t, std::size_t i) { return t.known ? const_reg(t.values[i]) : t.regs[i]; }
  std::vector<int> regs(const Tensor& t) {
    if (!t.known) return t.regs;
    std::vector<int> r(t.values.size());
    for (std::size_t i = 0; i < r.size(); ++i) r[i] = const_reg(t.values[i]);
    return r;
  }

  // A tensor with the elements of `src` at the flat indices `take`, as `shape`.
  static Tensor gather_elements(const Tensor& src, const std::vector<std::size_t>& take, Shape shape) {
    Tensor r;
    r.shape = std::move(shape);
    r.known = src.known;
    r.integer = src.integer;
    if (src.known) {
      r.values.reserve(take.size());
      for (std::size_t k : take) r.values.push_back(src.values[k]);
    } else {
      r.regs.reserve(take.size());
      for (std::size_t k : take) r.regs.push_back(src.regs[k]);
    }
    return r;
  }

  Tensor runtime(Shape shape, int first, std::int64_t n) {
    Tensor r;
    r.shape = std::move(shape);
    r.regs.resize(static_cast<std::size_t>(n));
    for (std::int64_t i = 0; i < n; ++i) r.regs[static_cast<std::size_t>(i)] = first + static_cast<int>(i);
    return r;
  }

  Tensor from_proto(const onnx::TensorProto& t, const std::string& what) const;
  const Tensor& input(const onnx::NodeProto& n, int k) const;
  bool has_input(const onnx::NodeProto& n, int k) const { return k < n.input_size() && !n.input(k).empty(); }
  std::vector<std::int64_t> known_ints(const Tensor& t, const std::string& what) const;
  std::int64_t axis_of(std::int64_t axis, std::size_t rank, const std::string& what) const;

  void node(const onnx::NodeProto& n);
  Tensor binary(const std::string& op, const Tensor& a, const Tensor& b);
  Tensor unary(const Tensor& a, Activation act, double param);
  Tensor matmul(const Tensor& A, std::int64_t M, std::int64_t K, const Tensor& B, std::int64_t N, bool ta, bool tb);
  Tensor scale(const Tensor& a, double s, double t);
};

// ---- attributes ---------------------------------------------------------------

const onnx::AttributeProto* find_attr(const onnx::NodeProto& n, const char* name) {
  for (const auto& a : n.attribute())
    if (a.name() == name) return &a;
  return nullptr;
}
// Integer attributes are clamped to +-2^62, as known_ints clamps constant
// tensors: every use clamps or refuses values that large, and the clamp keeps
// the offsets and step arithmetic on them (a Slice's b - e + step) in range.
std::int64_t clamp_int(std::int64_t v) { return std::clamp<std::int64_t>(v, -(std::int64_t{1} << 62), std::int64_t{1} << 62); }
std::int64_t attr_int(const onnx::NodeProto& n, const char* name, std::int64_t def) {
  const auto* a = find_attr(n, name);
  return a ? clamp_int(a->i()) : def;
}
double attr_float(const onnx::NodeProto& n, const char* name, double def) {
  const auto* a = find_attr(n, name);
  return a ? static_cast<double>(a->f()) : def;
}
bool attr_ints(const onnx::NodeProto& n, const char* name, std::vector<std::int64_t>& out) {
  const auto* a = find_attr(n, name);
  if (!a) return false;
  out.clear();
  for (std::int64_t v : a->ints()) out.push_back(clamp_int(v));
  return true;
}

// ---- tensors ------------------------------------------------------------------

template <class T>
void read_raw(const std::string& raw, std::size_t n, std::vector<double>& out) {
  out.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    T v;
    std::memcpy(&v, raw.data() + i * sizeof(T), sizeof(T));  // little-endian, as on this host
    out[i] = static_cast<double>(v);
  }
}

Tensor Compiler::from_proto(const onnx::TensorProto& t, const std::string& what) const {
  Tensor r;
  for (std::int64_t d : t.dims()) r.shape.push_back(d);
  const std::size_t n = static_cast<std::size_t>(checked_count(r.shape));
  if (t.data_location() == onnx::TensorProto::EXTERNAL)
    fail(what + " keeps its data in an external file",
         "save the model with every tensor inside the .onnx file (torch.onnx.export does below 2 GB)");
  const std::string& raw = t.raw_data();
  auto need = [&](std::size_t size) {
    if (raw.size() != n * size)
      fail(what + " has " + std::to_string(raw.size()) + " bytes of data for " + std::to_string(n) +
           " elements of " + std::to_string(size) + " bytes");
  };
  switch (t.data_type()) {
    case onnx::TensorProto::FLOAT:
      if (!raw.empty() || n == 0) { need(4); read_raw<float>(raw, n, r.values); }
      else r.values.assign(t.float_data().begin(), t.float_data().end());
      break;
    case onnx::TensorProto::DOUBLE:
      if (!raw.empty() || n == 0) { need(8); read_raw<double>(raw, n, r.values); }
      else r.values.assign(t.double_data().begin(), t.double_data().end());
      break;
    case onnx::TensorProto::INT64:
      r.integer = true;
      if (!raw.empty() || n == 0) { need(8); read_raw<std::int64_t>(raw, n, r.values); }
      else for (auto v : t.int64_data()) r.values.push_back(static_cast<double>(v));
      break;
    case onnx::TensorProto::INT32:
      r.integer = true;
      if (!raw.empty() || n == 0) { need(4); read_raw<std::int32_t>(raw, n, r.values); }
      else for (auto v : t.int32_data()) r.values.push_back(static_cast<double>(v));
      break;
    default:
      fail(what + " has element type " + std::to_string(t.data_type()) +
               ", which this reader does not take (float, double, int32, int64)",
           "export the model in float32 or float64");
  }
  if (r.values.size() != n)
    fail(what + " holds " + std::to_string(r.values.size()) + " values for shape " + shape_text(r.shape));
  for (double v : r.values)
    if (!std::isfinite(v)) fail(what + " holds a value that is not finite", "check the trained weights for NaN / inf");
  r.known = true;
  return r;
}

const Tensor& Compiler::input(const onnx::NodeProto& n, int k) const {
  if (k >= n.input_size() || n.input(k).empty()) fail("input " + std::to_string(k) + " is missing");
  auto it = tensors_.find(n.input(k));
  if (it == tensors_.end())
    fail("input " + std::to_string(k) + " '" + printable(n.input(k)) + "' is not produced before this node",
         "the nodes must be in topological order, as the ONNX standard requires");
  return it->second;
}

std::vector<std::int64_t> Compiler::known_ints(const Tensor& t, const std::string& what) const {
  if (!t.known)
    fail(what + " depends on the graph's input; it must be known when the graph is loaded",
         "shapes and indices must be constants (torch.onnx.export with fixed shapes gives this)");
  std::vector<std::int64_t> r;
  for (double v : t.values) {
    if (!std::isfinite(v) || v != std::trunc(v)) fail(what + " holds " + std::to_string(v) + ", not an integer");
    // Exporters write INT64_MAX / INT64_MIN for "to the end" (a Slice clamps
    // them); values that large are clamped to +-2^62, which every use clamps or
    // refuses the same way.
    r.push_back(static_cast<std::int64_t>(std::clamp(v, -0x1p62, 0x1p62)));
  }
  return r;
}

std::int64_t Compiler::axis_of(std::int64_t axis, std::size_t rank, const std::string& what) const {
  const auto r = static_cast<std::int64_t>(rank);
  if (axis < -r || axis >= r)
    fail(what + " " + std::to_string(axis) + " is outside a tensor of rank " + std::to_string(rank));
  return axis < 0 ? axis + r : axis;
}

// Calls f(idx) for every multi-index of the shape s, in row-major order.
template <class F>
void for_each_index(const Shape& s, F f) {
  std::int64_t total = 1;
  for (std::int64_t d : s) total *= d;
  std::vector<std::int64_t> idx(s.size(), 0);
  for (std::int64_t k = 0; k < total; ++k) {
    f(idx);
    for (std::size_t a = s.size(); a-- > 0;) {
      if (++idx[a] < s[a]) break;
      idx[a] = 0;
    }
  }
}

// Row-major strides.
std::vector<std::int64_t> strides(const Shape& s) {
  std::vector<std::int64_t> st(s.size(), 1);
  for (std::size_t i = s.size(); i-- > 1;) st[i - 1] = st[i] * s[i];
  return st;
}

// For each element of `to` (row-major), the flat index of the element of `from`
// that numpy-style broadcasting sends there (from is right-aligned in to).
std::vector<std::size_t> broadcast_map(const Shape& from, const Shape& to) {
  const std::vector<std::int64_t> fs = strides(from);
  std::vector<std::size_t> map;
  const std::size_t off = to.size() - from.size();
  for_each_index(to, [&](const std::vector<std::int64_t>& idx) {
    std::int64_t k = 0;
    for (std::size_t a = 0; a < from.size(); ++a)
      if (from[a] != 1) k += idx[a + off] * fs[a];
    map.push_back(static_cast<std::size_t>(k));
  });
  return map;
}

Tensor Compiler::scale(const Tensor& a, double s, double t) {
  const std::int64_t n = static_cast<std::int64_t>(a.known ? a.values.size() : a.regs.size());
  GraphStep st;
  st.kind = GraphStep::Kind::kScale;
  st.count = static_cast<int>(n);
  st.a = regs(a);
  st.s.assign(static_cast<std::size_t>(n), s);
  st.t.assign(static_cast<std::size_t>(n), t);
  st.out = fresh(n);
  g_.steps.push_back(st);
  return runtime(a.shape, st.out, n);
}

Tensor Compiler::unary(const Tensor& a, Activation act, double param) {
  const std::int64_t n = static_cast<std::int64_t>(a.known ? a.values.size() : a.regs.size());
  if (a.integer) fail("an arithmetic operation on an integer tensor", "only shapes and indices may be integers");
  GraphStep st;
  st.kind = GraphStep::Kind::kUnary;
  st.act = act;
  st.param = param;
  st.count = static_cast<int>(n);
  st.a = regs(a);
  st.out = fresh(n);
  g_.steps.push_back(st);
  return runtime(a.shape, st.out, n);
}

Tensor Compiler::binary(const std::string& op, const Tensor& a, const Tensor& b) {
  // The broadcast shape.
  Shape out(std::max(a.shape.size(), b.shape.size()), 1);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::size_t ia = i + a.shape.size(), ib = i + b.shape.size();
    const std::int64_t da = ia >= out.size() ? a.shape[ia - out.size()] : 1;
    const std::int64_t db = ib >= out.size() ? b.shape[ib - out.size()] : 1;
    if (da != db && da != 1 && db != 1)
      fail("operands of shapes " + shape_text(a.shape) + " and " + shape_text(b.shape) + " do not broadcast");
    out[i] = da == 1 ? db : da;
  }
  const std::int64_t n = checked_count(out);
  const std::vector<std::size_t> ma = broadcast_map(a.shape, out), mb = broadcast_map(b.shape, out);
  if (a.known && b.known && a.integer && b.integer) {
    // Shape arithmetic: exact in int64 (values are below 2^53 in magnitude).
    Tensor r;
    r.shape = out;
    r.known = r.integer = true;
    for (std::int64_t i = 0; i < n; ++i) {
      const auto x = static_cast<std::int64_t>(a.values[ma[static_cast<std::size_t>(i)]]);
      const auto y = static_cast<std::int64_t>(b.values[mb[static_cast<std::size_t>(i)]]);
      std::int64_t v = 0;
      if (op == "Add") v = x + y;
      else if (op == "Sub") v = x - y;
      else if (op == "Mul") v = x * y;
      else {
        if (y == 0) fail("an integer division by zero");
        v = x / y;
      }
      r.values.push_back(static_cast<double>(v));
    }
    return r;
  }
  if (a.integer || b.integer) fail("an arithmetic operation on an integer tensor", "only shapes and indices may be integers");
  Tensor A = gather_elements(a, ma, out), B = gather_elements(b, mb, out);
  if (B.known && !A.known) {
    // x op c: one scale step.
    GraphStep st;
    st.kind = GraphStep::Kind::kScale;
    st.count = static_cast<int>(n);
    st.a = A.regs;
    for (double c : B.values) {
      if (op == "Div" && c == 0) fail("a division by the constant 0");
      st.s.push_back(op == "Mul" || op == "Div" ? c : 1.0);
      st.t.push_back(op == "Add" ? c : op == "Sub" ? -c : 0.0);
    }
    st.divide = op == "Div";
    st.out = fresh(n);
    g_.steps.push_back(st);
    return runtime(out, st.out, n);
  }
  if (A.known && !B.known && op != "Div") {
    // c op x.
    GraphStep st;
    st.kind = GraphStep::Kind::kScale;
    st.count = static_cast<int>(n);
    st.a = B.regs;
    for (double c : A.values) {
      st.s.push_back(op == "Mul" ? c : op == "Sub" ? -1.0 : 1.0);
      st.t.push_back(op == "Mul" ? 0.0 : c);
    }
    st.out = fresh(n);
    g_.steps.push_back(st);
    return runtime(out, st.out, n);
  }
  if (op == "Div") {
    // a / b = a * b^-1 (b's reciprocal bounded as a function of b).
    return binary("Mul", A, unary(B, Activation::kPow, -1.0));
  }
  GraphStep st;
  st.kind = op == "Add" ? GraphStep::Kind::kAdd : op == "Sub" ? GraphStep::Kind::kSub : GraphStep::Kind::kMul;
  st.count = static_cast<int>(n);
  st.a = regs(A);
  st.b = regs(B);
  st.out = fresh(n);
  g_.steps.push_back(st);
  return runtime(out, st.out, n);
}

// Y = op(A) op(B) for A [M, K] and B [K, N] (ta / tb: stored transposed).
Tensor Compiler::matmul(const Tensor& A, std::int64_t M, std::int64_t K, const Tensor& B, std::int64_t N, bool ta,
                        bool tb) {
  auto ia = [&](std::int64_t i, std::int64_t k) { return static_cast<std::size_t>(ta ? k * M + i : i * K + k); };
  auto ib = [&](std::int64_t k, std::int64_t j) { return static_cast<std::size_t>(tb ? j * K + k : k * N + j); };
  if (A.integer || B.integer) fail("a matrix product of integer tensors");
  const std::int64_t n = checked_count({M, N});
  if (K > 0 && n > kMaxProductTerms / K)
    fail("a matrix product of " + std::to_string(M) + " x " + std::to_string(K) + " and " + std::to_string(K) +
             " x " + std::to_string(N) + " is too large",
         "a network this large is beyond the verifier");
  const int first = fresh(n);
  if (B.known) {
    // The common case: a constant weight. One linear step per row of A.
    Eigen::MatrixXd W(N, K);
    for (std::int64_t j = 0; j < N; ++j)
      for (std::int64_t k = 0; k < K; ++k) W(j, k) = B.values[ib(k, j)];
    for (std::int64_t i = 0; i < M; ++i) {
      GraphStep st;
      st.kind = GraphStep::Kind::kLinear;
      st.count = static_cast<int>(N);
      st.out = first + static_cast<int>(i * N);
      for (std::int64_t k = 0; k < K; ++k) st.a.push_back(reg(A, ia(i, k)));
      st.weight = W;
      st.bias = Eigen::VectorXd::Zero(N);
      g_.steps.push_back(std::move(st));
    }
  } else if (A.known) {
    for (std::int64_t i = 0; i < M; ++i)
      for (std::int64_t j = 0; j < N; ++j) {
        GraphStep st;
        st.kind = GraphStep::Kind::kLinear;
        st.count = 1;
        st.out = first + static_cast<int>(i * N + j);
        st.weight.resize(1, K);
        for (std::int64_t k = 0; k < K; ++k) {
          st.a.push_back(reg(B, ib(k, j)));
          st.weight(0, k) = A.values[ia(i, k)];
        }
        st.bias = Eigen::VectorXd::Zero(1);
        g_.steps.push_back(std::move(st));
      }
  } else {
    GraphStep st;
    st.kind = GraphStep::Kind::kDot;
    st.count = static_cast<int>(n);
    st.len = static_cast<int>(K);
    st.out = first;
    for (std::int64_t i = 0; i < M; ++i)
      for (std::int64_t j = 0; j < N; ++j)
        for (std::int64_t k = 0; k < K; ++k) {
          st.a.push_back(reg(A, ia(i, k)));
          st.b.push_back(reg(B, ib(k, j)));
        }
    g_.steps.push_back(std::move(st));
  }
  return runtime({M, N}, first, n);
}

// ---- nodes --------------------------------------------------------------------

// The elementwise operators without attributes, as an activation and its parameter.
std::optional<std::pair<Activation, double>> unary_op(const std::string& op) {
  static const std::map<std::string, std::pair<Activation, double>> kOps = {
      {"Tanh", {Activation::kTanh, 1.0}},  {"Sigmoid", {Activation::kSigmoid, 1.0}},
      {"Softplus", {Activation::kSoftplus, 1.0}}, {"Relu", {Activation::kRelu, 1.0}},
      {"Exp", {Activation::kExp, 1.0}},    {"Log", {Activation::kLog, 1.0}},
      {"Sin", {Activation::kSin, 1.0}},    {"Cos", {Activation::kCos, 1.0}},
      {"Sqrt", {Activation::kPow, 0.5}},   {"Reciprocal", {Activation::kPow, -1.0}},
  };
  const auto it = kOps.find(op);
  if (it == kOps.end()) return std::nullopt;
  return it->second;
}

void Compiler::node(const onnx::NodeProto& n) {
  const std::string& op = n.op_type();
  if (!n.domain().empty() && n.domain() != "ai.onnx")
    fail("the operator " + printable(op) + " of domain '" + printable(n.domain()) + "' is not supported",
         "only the default ONNX domain is read");
  ++g_.op_counts[op];
  const int opset = g_.opset;
  std::vector<Tensor> outs;
  auto one = [&](Tensor t) {
    checked_count(t.shape);
    outs.push_back(std::move(t));
  };

  if (op == "Identity" || op == "Dropout") {
    one(input(n, 0));
    if (op == "Dropout" && n.output_size() > 1 && !n.output(1).empty())
      fail("a Dropout whose mask is used", "export the model in eval() mode");
  } else if (op == "Cast") {
    Tensor t = input(n, 0);
    const std::int64_t to = attr_int(n, "to", 1);
    const bool to_float = to == onnx::TensorProto::FLOAT || to == onnx::TensorProto::DOUBLE ||
                          to == onnx::TensorProto::FLOAT16 || to == onnx::TensorProto::BFLOAT16;
    const bool to_int = to == onnx::TensorProto::INT64 || to == onnx::TensorProto::INT32;
    if (to_float) {
      t.integer = false;  // the real value itself (float rounding is not modelled)
    } else if (to_int) {
      if (!t.known) fail("a Cast of the graph's input to an integer type", "the verifier bounds real functions only");
      for (double& v : t.values) v = std::trunc(v);
      t.integer = true;
    } else {
      fail("a Cast to element type " + std::to_string(to) + " is not supported");
    }
    one(std::move(t));
  } else if (op == "Constant") {
    Tensor t;
    if (const auto* a = find_attr(n, "value")) {
      t = from_proto(a->t(), "the Constant's value");
    } else if (const auto* f = find_attr(n, "value_float")) {
      t.known = true;
      t.values = {static_cast<double>(f->f())};
    } else if (const auto* fs = find_attr(n, "value_floats")) {
      t.known = true;
      t.shape = {fs->floats_size()};
      for (float v : fs->floats()) t.values.push_back(v);
    } else if (const auto* i = find_attr(n, "value_int")) {
      t.known = t.integer = true;
      t.values = {static_cast<double>(i->i())};
    } else if (const auto* is = find_attr(n, "value_ints")) {
      t.known = t.integer = true;
      t.shape = {is->ints_size()};
      for (auto v : is->ints()) t.values.push_back(static_cast<double>(v));
    } else {
      fail("a Constant without a value, value_float(s) or value_int(s)");
    }
    one(std::move(t));
  } else if (op == "ConstantOfShape") {
    const std::vector<std::int64_t> s = known_ints(input(n, 0), "the shape");
    Tensor t;
    t.shape.assign(s.begin(), s.end());
    t.known = true;
    double v = 0;
    if (const auto* a = find_attr(n, "value")) {
      const Tensor c = from_proto(a->t(), "the ConstantOfShape's value");
      if (c.values.size() != 1) fail("a ConstantOfShape value with more than one element");
      v = c.values[0];
      t.integer = c.integer;
    }
    t.values.assign(static_cast<std::size_t>(checked_count(t.shape)), v);
    one(std::move(t));
  } else if (op == "Shape") {
    const Tensor& x = input(n, 0);
    const auto r = static_cast<std::int64_t>(x.shape.size());
    std::int64_t start = attr_int(n, "start", 0), end = attr_int(n, "end", r);
    if (start < 0) start += r;
    if (end < 0) end += r;
    start = std::clamp<std::int64_t>(start, 0, r);
    end = std::clamp<std::int64_t>(end, 0, r);
    Tensor t;
    t.known = t.integer = true;
    for (std::int64_t i = start; i < end; ++i) t.values.push_back(static_cast<double>(x.shape[static_cast<std::size_t>(i)]));
    t.shape = {static_cast<std::int64_t>(t.values.size())};
    one(std::move(t));
  } else if (op == "Reshape" || op == "Flatten" || op == "Squeeze" || op == "Unsqueeze") {
    const Tensor& x = input(n, 0);
    const std::int64_t total = checked_count(x.shape);
    Shape s;
    if (op == "Reshape") {
      const std::vector<std::int64_t> want = known_ints(input(n, 1), "the Reshape's shape");
      const bool allowzero = attr_int(n, "allowzero", 0) != 0;
      std::int64_t known = 1, infer = -1;
      for (std::size_t i = 0; i < want.size(); ++i) {
        std::int64_t d = want[i];
        if (d == 0 && !allowzero) {
          if (i >= x.shape.size()) fail("a Reshape copies dimension " + std::to_string(i) + " that the input lacks");
          d = x.shape[i];
        }
        if (d == -1) {
          if (infer >= 0) fail("a Reshape with two -1 dimensions");
          infer = static_cast<std::int64_t>(i);
          s.push_back(1);
          continue;
        }
        if (d < 0) fail("a Reshape to dimension " + std::to_string(d));
        s.push_back(d);
        if (known > kMaxElements / std::max<std::int64_t>(d, 1)) fail("a Reshape to a shape too large");
        known *= std::max<std::int64_t>(d, 1);
      }
      if (infer >= 0) {
        if (known == 0 || total % known != 0)
          fail("a Reshape of " + std::to_string(total) + " elements to " + shape_text(Shape(want.begin(), want.end())));
        s[static_cast<std::size_t>(infer)] = total / known;
      }
    } else if (op == "Flatten") {
      const std::int64_t axis = attr_int(n, "axis", 1);
      const std::int64_t a = axis == static_cast<std::int64_t>(x.shape.size())
                                 ? axis
                                 : axis_of(axis, x.shape.size(), "the Flatten axis");
      std::int64_t lo = 1;
      for (std::int64_t i = 0; i < a; ++i) lo *= x.shape[static_cast<std::size_t>(i)];
      s = {lo, lo == 0 ? 0 : total / lo};
    } else {
      std::vector<std::int64_t> axes;
      const bool as_input = opset >= 13;
      if (as_input ? has_input(n, 1) : attr_ints(n, "axes", axes)) {
        if (as_input) axes = known_ints(input(n, 1), "the axes");
      } else if (op == "Unsqueeze") {
        fail("an Unsqueeze without axes");
      }
      if (op == "Squeeze") {
        std::vector<bool> drop(x.shape.size(), false);
        if (axes.empty()) {
          for (std::size_t i = 0; i < x.shape.size(); ++i) drop[i] = x.shape[i] == 1;
        } else {
          for (std::int64_t a : axes) {
            const std::int64_t k = axis_of(a, x.shape.size(), "the Squeeze axis");
            if (x.shape[static_cast<std::size_t>(k)] != 1) fail("a Squeeze of a dimension that is not 1");
            drop[static_cast<std::size_t>(k)] = true;
          }
        }
        for (std::size_t i = 0; i < x.shape.size(); ++i)
          if (!drop[i]) s.push_back(x.shape[i]);
      } else {
        const std::size_t rank = x.shape.size() + axes.size();
        std::vector<bool> inserted(rank, false);
        for (std::int64_t a : axes) inserted[static_cast<std::size_t>(axis_of(a, rank, "the Unsqueeze axis"))] = true;
        std::size_t k = 0;
        for (std::size_t i = 0; i < rank; ++i) s.push_back(inserted[i] ? 1 : x.shape[k++]);
      }
    }
    if (count(s) != total) fail("a " + op + " from " + shape_text(x.shape) + " to " + shape_text(s));
    Tensor t = x;
    t.shape = s;
    one(std::move(t));
  } else if (op == "Transpose") {
    const Tensor& x = input(n, 0);
    const std::size_t r = x.shape.size();
    std::vector<std::int64_t> perm;
    if (!attr_ints(n, "perm", perm))
      for (std::size_t i = 0; i < r; ++i) perm.push_back(static_cast<std::int64_t>(r - 1 - i));
    if (perm.size() != r) fail("a Transpose perm of the wrong length");
    Shape s(r);
    std::vector<bool> seen(r, false);
    for (std::size_t i = 0; i < r; ++i) {
      const auto p = static_cast<std::size_t>(axis_of(perm[i], r, "the Transpose perm entry"));
      if (seen[p]) fail("a Transpose perm that repeats an axis");
      seen[p] = true;
      s[i] = x.shape[p];
    }
    const std::vector<std::int64_t> xs = strides(x.shape);
    std::vector<std::size_t> take;
    checked_count(s);
    for_each_index(s, [&](const std::vector<std::int64_t>& idx) {
      std::int64_t k = 0;
      for (std::size_t i = 0; i < r; ++i)
        k += idx[i] * xs[static_cast<std::size_t>(perm[i] < 0 ? perm[i] + static_cast<std::int64_t>(r) : perm[i])];
      take.push_back(static_cast<std::size_t>(k));
    });
    one(gather_elements(x, take, s));
  } else if (op == "Concat") {
    if (n.input_size() == 0) fail("a Concat without inputs");
    const Tensor& first = input(n, 0);
    const std::int64_t axis = axis_of(attr_int(n, "axis", 0), first.shape.size(), "the Concat axis");
    Shape s = first.shape;
    s[static_cast<std::size_t>(axis)] = 0;
    bool known = true, integer = true;
    for (int k = 0; k < n.input_size(); ++k) {
      const Tensor& t = input(n, k);
      if (t.shape.size() != first.shape.size()) fail("a Concat of tensors of different ranks");
      for (std::size_t i = 0; i < s.size(); ++i)
        if (static_cast<std::int64_t>(i) != axis && t.shape[i] != first.shape[i])
          fail("a Concat of shapes " + shape_text(first.shape) + " and " + shape_text(t.shape));
      s[static_cast<std::size_t>(axis)] += t.shape[static_cast<std::size_t>(axis)];
      known = known && t.known;
      integer = integer && t.integer;
    }
    checked_count(s);
    Tensor r;
    r.shape = s;
    r.known = known;
    r.integer = integer && known;
    std::int64_t outer = 1;
    for (std::int64_t i = 0; i < axis; ++i) outer *= s[static_cast<std::size_t>(i)];
    for (std::int64_t o = 0; o < outer; ++o)
      for (int k = 0; k < n.input_size(); ++k) {
        const Tensor& t = input(n, k);
        const std::int64_t block = checked_count(t.shape) / std::max<std::int64_t>(outer, 1);
        for (std::int64_t e = 0; e < block; ++e) {
          const auto idx = static_cast<std::size_t>(o * block + e);
          if (known) r.values.push_back(t.values[idx]);
          else r.regs.push_back(reg(t, idx));
        }
      }
    one(std::move(r));
  } else if (op == "Slice") {
    const Tensor& x = input(n, 0);
    const std::size_t r = x.shape.size();
    std::vector<std::int64_t> starts, ends, axes, steps;
    if (opset >= 10) {
      starts = known_ints(input(n, 1), "the Slice starts");
      ends = known_ints(input(n, 2), "the Slice ends");
      if (has_input(n, 3)) axes = known_ints(input(n, 3), "the Slice axes");
      if (has_input(n, 4)) steps = known_ints(input(n, 4), "the Slice steps");
    } else {
      attr_ints(n, "starts", starts);
      attr_ints(n, "ends", ends);
      attr_ints(n, "axes", axes);
    }
    if (axes.empty())
      for (std::size_t i = 0; i < starts.size(); ++i) axes.push_back(static_cast<std::int64_t>(i));
    if (steps.empty()) steps.assign(starts.size(), 1);
    if (ends.size() != starts.size() || axes.size() != starts.size() || steps.size() != starts.size())
      fail("a Slice whose starts, ends, axes and steps differ in length");
    std::vector<std::int64_t> lo(r, 0), step(r, 1);
    Shape s = x.shape;
    for (std::size_t i = 0; i < starts.size(); ++i) {
      const auto a = static_cast<std::size_t>(axis_of(axes[i], r, "the Slice axis"));
      const std::int64_t d = x.shape[a];
      if (steps[i] == 0) fail("a Slice with step 0");
      std::int64_t b = starts[i], e = ends[i];
      if (b < 0) b += d;
      if (e < 0) e += d;
      if (steps[i] > 0) {
        b = std::clamp<std::int64_t>(b, 0, d);
        e = std::clamp<std::int64_t>(e, 0, d);
        s[a] = e > b ? (e - b + steps[i] - 1) / steps[i] : 0;
      } else {
        b = std::clamp<std::int64_t>(b, -1, d - 1);
        e = std::clamp<std::int64_t>(e, -1, d - 1);
        s[a] = b > e ? (b - e + (-steps[i]) - 1) / (-steps[i]) : 0;
      }
      lo[a] = b;
      step[a] = steps[i];
    }
    const std::vector<std::int64_t> xs = strides(x.shape);
    checked_count(s);
    std::vector<std::size_t> take;
    for_each_index(s, [&](const std::vector<std::int64_t>& idx) {
      std::int64_t k = 0;
      for (std::size_t i = 0; i < r; ++i) k += (lo[i] + idx[i] * step[i]) * xs[i];
      take.push_back(static_cast<std::size_t>(k));
    });
    one(gather_elements(x, take, s));
  } else if (op == "Gather") {
    const Tensor& x = input(n, 0);
    const Tensor& ind = input(n, 1);
    const std::vector<std::int64_t> indices = known_ints(ind, "the Gather indices");
    const std::size_t r = x.shape.size();
    if (r == 0) fail("a Gather from a scalar");
    const auto axis = static_cast<std::size_t>(axis_of(attr_int(n, "axis", 0), r, "the Gather axis"));
    Shape s(x.shape.begin(), x.shape.begin() + static_cast<std::ptrdiff_t>(axis));
    s.insert(s.end(), ind.shape.begin(), ind.shape.end());
    s.insert(s.end(), x.shape.begin() + static_cast<std::ptrdiff_t>(axis) + 1, x.shape.end());
    std::int64_t outer = 1, inner = 1;
    for (std::size_t i = 0; i < axis; ++i) outer *= x.shape[i];
    for (std::size_t i = axis + 1; i < r; ++i) inner *= x.shape[i];
    const std::int64_t d = x.shape[axis];
    checked_count(s);
    std::vector<std::size_t> take;
    for (std::int64_t o = 0; o < outer; ++o)
      for (std::int64_t q : indices) {
        const std::int64_t k = q < 0 ? q + d : q;
        if (k < 0 || k >= d) fail("a Gather index " + std::to_string(q) + " outside a dimension of " + std::to_string(d));
        for (std::int64_t e = 0; e < inner; ++e) take.push_back(static_cast<std::size_t>((o * d + k) * inner + e));
      }
    one(gather_elements(x, take, s));
  } else if (op == "Expand") {
    const Tensor& x = input(n, 0);
    const std::vector<std::int64_t> want = known_ints(input(n, 1), "the Expand shape");
    Shape s(std::max(x.shape.size(), want.size()), 1);
    for (std::size_t i = 0; i < s.size(); ++i) {
      const std::size_t ix = i + x.shape.size(), iw = i + want.size();
      const std::int64_t dx = ix >= s.size() ? x.shape[ix - s.size()] : 1;
      const std::int64_t dw = iw >= s.size() ? want[iw - s.size()] : 1;
      if (dx != dw && dx != 1 && dw != 1) fail("an Expand of " + shape_text(x.shape) + " that does not broadcast");
      s[i] = dx == 1 ? dw : dx;
    }
    checked_count(s);
    one(gather_elements(x, broadcast_map(x.shape, s), s));
  } else if (op == "Add" || op == "Sub" || op == "Mul" || op == "Div") {
    one(binary(op, input(n, 0), input(n, 1)));
  } else if (op == "Neg") {
    const Tensor& x = input(n, 0);
    if (x.known && x.integer) {
      Tensor t = x;
      for (double& v : t.values) v = -v;
      one(std::move(t));
    } else {
      one(scale(x, -1.0, 0.0));
    }
  } else if (const auto u = unary_op(op)) {
    one(unary(input(n, 0), u->first, u->second));
  } else if (op == "LeakyRelu") {
    const double a = attr_float(n, "alpha", 0.01);
    if (!(a >= 0 && a <= 1)) fail("a LeakyRelu alpha of " + std::to_string(a) + "; the verifier takes 0 to 1");
    one(unary(input(n, 0), Activation::kLeakyRelu, a));
  } else if (op == "Elu") {
    const double a = attr_float(n, "alpha", 1.0);
    if (!(a > 0 && std::isfinite(a))) fail("an Elu alpha of " + std::to_string(a) + "; expected > 0");
    one(unary(input(n, 0), Activation::kElu, a));
  } else if (op == "Pow") {
    const Tensor& x = input(n, 0);
    const Tensor& y = input(n, 1);
    if (!y.known)
      fail("a Pow whose exponent depends on the graph's input",
           "write x^y as exp(y * log(x)) in the model, or use a constant exponent");
    if (y.values.empty()) fail("a Pow with an empty exponent");
    const double p = y.values[0];
    for (double v : y.values)
      if (v != p) fail("a Pow whose exponent differs between elements", "use one constant exponent per Pow");
    if (p == 1) {
      one(x);
    } else {
      // The exponent broadcasts against x; x keeps its shape unless y is larger.
      Tensor t = unary(x, Activation::kPow, p);
      if (count(y.shape) > 1) {
        Tensor ones;
        ones.shape = y.shape;
        ones.known = true;
        ones.values.assign(y.values.size(), 1.0);
        t = binary("Mul", t, ones);
      }
      one(std::move(t));
    }
  } else if (op == "Gemm") {
    const Tensor& A = input(n, 0);
    const Tensor& B = input(n, 1);
    if (A.shape.size() != 2 || B.shape.size() != 2)
      fail("a Gemm of shapes " + shape_text(A.shape) + " and " + shape_text(B.shape) + "; expected matrices");
    const bool ta = attr_int(n, "transA", 0) != 0, tb = attr_int(n, "transB", 0) != 0;
    const double alpha = attr_float(n, "alpha", 1.0), beta = attr_float(n, "beta", 1.0);
    const std::int64_t M = ta ? A.shape[1] : A.shape[0], K = ta ? A.shape[0] : A.shape[1];
    const std::int64_t KB = tb ? B.shape[1] : B.shape[0], N = tb ? B.shape[0] : B.shape[1];
    if (K != KB) fail("a Gemm of shapes " + shape_text(A.shape) + " and " + shape_text(B.shape) + " that do not chain");
    Tensor Y = matmul(A, M, K, B, N, ta, tb);
    if (alpha != 1) Y = scale(Y, alpha, 0.0);
    if (has_input(n, 2) && beta != 0) {
      Tensor C = input(n, 2);
      if (beta != 1) C = scale(C, beta, 0.0);
      Y = binary("Add", Y, C);
      if (Y.shape != Shape{M, N}) fail("a Gemm bias of shape " + shape_text(input(n, 2).shape) + " that widens the result");
    }
    one(std::move(Y));
  } else if (op == "MatMul") {
    const Tensor& A = input(n, 0);
    const Tensor& B = input(n, 1);
    if (A.shape.empty() || B.shape.empty()) fail("a MatMul of a scalar");
    // B: [K, N] (rank 1: [K] as a column); batch dimensions of B must all be 1.
    const std::size_t rb = B.shape.size();
    const std::int64_t K = rb == 1 ? B.shape[0] : B.shape[rb - 2], N = rb == 1 ? 1 : B.shape[rb - 1];
    for (std::size_t i = 0; i + 2 < rb; ++i)
      if (B.shape[i] != 1) fail("a MatMul whose second operand is batched (" + shape_text(B.shape) + ")");
    const std::size_t ra = A.shape.size();
    const std::int64_t KA = A.shape[ra - 1];
    if (KA != K) fail("a MatMul of shapes " + shape_text(A.shape) + " and " + shape_text(B.shape) + " that do not chain");
    const std::int64_t M = checked_count(A.shape) / std::max<std::int64_t>(K, 1);
    Tensor Y = matmul(A, M, K, B, N, false, false);
    Shape s(A.shape.begin(), A.shape.end() - 1);
    if (rb > 1) s.push_back(N);
    while (s.size() < rb) s.insert(s.begin(), 1);
    Y.shape = s;
    one(std::move(Y));
  } else {
    fail("the operator " + printable(op) + " is not supported",
         "supported: Gemm, MatMul, Add, Sub, Mul, Div, Neg, Tanh, Sigmoid, Softplus, Relu, LeakyRelu, Elu, Exp, Log, "
         "Sin, Cos, Sqrt, Reciprocal, Pow (constant exponent), Concat, Slice, Gather, Reshape, Flatten, Transpose, "
         "Squeeze, Unsqueeze, Expand, Shape, Constant, ConstantOfShape, Identity, Cast, Dropout "
         "(docs/checkpoint-format.md)");
  }
  for (std::size_t k = 0; k < outs.size() && static_cast<int>(k) < n.output_size(); ++k) {
    if (n.output(static_cast<int>(k)).empty()) continue;
    held_ += static_cast<std::int64_t>(outs[k].known ? outs[k].values.size() : outs[k].regs.size());
    if (held_ > kMaxTotalElements)
      fail("the graph's tensors hold more than " + std::to_string(kMaxTotalElements) + " elements in all",
           "a network this large is beyond the verifier");
    tensors_[n.output(static_cast<int>(k))] = std::move(outs[k]);
  }
}

void Compiler::run(const onnx::ModelProto& model, Eigen::Index in_width, Eigen::Index out_width,
                   const std::string& role, bool fuse) {
  for (const auto& o : model.opset_import())
    if (o.domain().empty() || o.domain() == "ai.onnx") g_.opset = static_cast<int>(o.version());
  if (g_.opset < 9 || g_.opset > 21)
    fail("the model imports ONNX opset " + std::to_string(g_.opset) + "; this reader takes opsets 9 to 21",
         "export with torch.onnx.export(..., opset_version=13) or later");
  const onnx::GraphProto& graph = model.graph();
  for (int i = 0; i < graph.initializer_size(); ++i) {
    const auto& t = graph.initializer(i);
    where_ = "graph initializer '" + printable(t.name()) + "'";
    tensors_[t.name()] = from_proto(t, "the initializer");
    held_ += static_cast<std::int64_t>(tensors_[t.name()].values.size());
    if (held_ > kMaxTotalElements) fail("the initializers hold more than " + std::to_string(kMaxTotalElements) + " values");
  }
  // The one real input: the graph's inputs that no initializer provides.
  std::vector<const onnx::ValueInfoProto*> inputs;
  for (const auto& v : graph.input())
    if (!tensors_.count(v.name())) inputs.push_back(&v);
  where_ = "graph inputs";
  if (inputs.size() != 1)
    fail("the graph has " + std::to_string(inputs.size()) + " inputs; " + role + " takes one, of width " +
             std::to_string(in_width),
         "export the network with one input tensor (torch.onnx.export(model, torch.zeros(1, " +
             std::to_string(in_width) + "), ...))");
  const auto& in = *inputs[0];
  Shape s;
  if (in.type().has_tensor_type() && in.type().tensor_type().has_shape()) {
    const auto& dims = in.type().tensor_type().shape().dim();
    for (int i = 0; i < dims.size(); ++i) s.push_back(dims[i].has_dim_value() ? dims[i].dim_value() : -1);
  } else {
    s = {1, static_cast<std::int64_t>(in_width)};
  }
  const bool ok = (s.size() == 2 && (s[0] == 1 || s[0] == -1) && (s[1] == in_width || s[1] == -1)) ||
                  (s.size() == 1 && (s[0] == in_width || s[0] == -1));
  if (!ok)
    fail("the graph's input '" + printable(in.name()) + "' has shape " + shape_text(s) + "; " + role +
             " reads [batch, " + std::to_string(in_width) + "]",
         "the input is [x; u] (or x, per \"inputs\") of one sample per row");
  if (s.size() == 2) s[0] = 1;
  s.back() = in_width;
  g_.input_width = in_width;
  tensors_[in.name()] = runtime(s, fresh(in_width), in_width);

  for (int i = 0; i < graph.node_size(); ++i) {
    const auto& nd = graph.node(i);
    where_ = "graph node " + std::to_string(i) + " '" + printable(nd.name()) + "' (" + printable(nd.op_type()) + ")";
    node(nd);
  }
  where_ = "graph outputs";
  if (graph.output_size() != 1)
    fail("the graph has " + std::to_string(graph.output_size()) + " outputs; " + role + " has one",
         "return one tensor from the module's forward");
  auto it = tensors_.find(graph.output(0).name());
  if (it == tensors_.end()) fail("the graph's output '" + printable(graph.output(0).name()) + "' is never computed");
  const Tensor& y = it->second;
  const std::int64_t total = count(y.shape);
  if (total != out_width)
    fail("the graph's output has shape " + shape_text(y.shape) + "; " + role + " gives " +
             std::to_string(out_width) + " values per sample",
         "check the network's output width against the model's dimensions (docs/checkpoint-format.md)");
  if (y.integer) fail("the graph's output is an integer tensor");
  g_.output_width = out_width;
  for (std::int64_t i = 0; i < total; ++i) g_.outputs.push_back(reg(y, static_cast<std::size_t>(i)));
  if (fuse) g_.fuse_layers();
}

}  // namespace

std::shared_ptr<const Graph> load_onnx_graph(const std::string& path, Eigen::Index input_width,
                                             Eigen::Index output_width, const std::string& role, bool fuse) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxFileBytes)
    throw InputError(path, "", "the ONNX file is larger than 1 GiB", "a network this large is beyond the verifier");
  // 0 bytes: an empty file, or a kernel file (/proc) whose reading may block.
  if (ec || size == 0)
    throw InputError(path, "", "the ONNX file is empty (0 bytes) or its size cannot be read",
                     "write the model with torch.onnx.export or onnx.save");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "cannot open the ONNX file for reading", "check the path and the permissions");
  std::string bytes;
  {
    std::ostringstream ss;
    ss << in.rdbuf();
    bytes = ss.str();
  }
  if (bytes.size() > kMaxFileBytes)
    throw InputError(path, "", "the ONNX file is larger than 1 GiB", "a network this large is beyond the verifier");
  onnx::ModelProto model;
  if (!model.ParseFromString(bytes))
    throw InputError(path, "", "not a valid ONNX model (the protobuf does not parse)",
                     "write the file with torch.onnx.export or onnx.save");
  auto g = std::make_shared<Graph>();
  g->file = path;
  g->sha256 = sha256_hex(bytes);
  Compiler(path, *g).run(model, input_width, output_width, role, fuse);
  return g;
}

}  // namespace asnde
