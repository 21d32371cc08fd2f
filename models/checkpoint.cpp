#include "models/checkpoint.hpp"

#include "asnde/version.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "models/json_source.hpp"
#include "models/onnx_graph.hpp"
#include "models/sha256.hpp"

namespace asnde {

Box Domain::joint() const {
  const Eigen::Index d = x.size() + u.size() + udot.size();
  Box b{Eigen::VectorXd(d), Eigen::VectorXd(d)};
  b.lo << x.lo, u.lo, udot.lo;
  b.hi << x.hi, u.hi, udot.hi;
  return b;
}

namespace {

constexpr int kMaxDim = 64;  // far above any model this toolkit can verify; guards typos

std::string plural(long k, const char* one, const char* many) {
  return std::to_string(k) + " " + (k == 1 ? one : many);
}

// Reads the fields a Network shares between the vector field and the metric.
// A network given as an ONNX graph ("onnx": a path relative to the checkpoint's
// directory): the graph is the whole map, so none of the layer fields may be
// given beside it.
void parse_onnx_network(const JsonNode& node, const JsonNode& onnx, Eigen::Index k, Eigen::Index out_width,
                        Network& net) {
  for (const char* key : {"layers", "input_mean", "input_std", "output_scale", "output_offset"})
    if (auto f = node.find(key))
      f->fail(std::string("\"") + key + "\" cannot be given beside \"onnx\": the graph is the whole network",
              "fold the standardization into the graph before exporting it, or give the network as layers");
  const std::string rel = onnx.string();
  if (rel.empty()) onnx.fail("expected the path of an .onnx file, found an empty string");
  std::filesystem::path p(rel);
  if (p.is_relative()) p = std::filesystem::path(node.file()).parent_path() / p;
  std::error_code ec;
  const auto st = std::filesystem::status(p, ec);
  if (ec || !std::filesystem::exists(st))
    onnx.fail("cannot find the ONNX file " + printable(p.string()),
              "the path is relative to the checkpoint's own directory");
  if (!std::filesystem::is_regular_file(st))
    onnx.fail(printable(p.string()) + " is not a regular file", "name the .onnx file itself");
  try {
    net.onnx = load_onnx_graph(p.string(), k, out_width, "the network at " + node.path());
    if (auto layers = layers_of_graph(*net.onnx))
      net.layers = std::move(*layers);
    else
      net.graph = net.onnx;
  } catch (const InputError& e) {
    // Named from the checkpoint (its file and JSON path) and inside the graph.
    onnx.fail("in the ONNX file " + printable(p.string()) + (e.where().empty() ? "" : ", " + e.where()) + ": " +
                  e.problem(),
              e.fix());
  }
  net.input_mean = Eigen::VectorXd::Zero(k);
  net.input_std = Eigen::VectorXd::Ones(k);
  net.output_scale = Eigen::VectorXd::Ones(out_width);
  net.output_offset = Eigen::VectorXd::Zero(out_width);
}

Network parse_network(const JsonNode& node, int n, int m, Eigen::Index out_width, const std::string& out_what,
                      bool allow_empty) {
  Network net;
  const std::optional<JsonNode> onnx = node.find("onnx");
  const JsonNode layers = onnx ? node : node.at("layers");
  const std::size_t count = onnx ? 1 : layers.expect_array(-1, "the network's layers");
  if (count == 0 && !allow_empty)
    layers.fail("expected at least one layer, found an empty array",
                "a metric network needs layers; use \"kind\": \"identity\" or \"constant\" for a fixed metric");

  if (auto in = node.find("inputs")) {
    const std::string s = in->string();
    if (s == "x")
      net.inputs = NetworkInputs::kX;
    else if (s == "xu")
      net.inputs = NetworkInputs::kXU;
    else
      in->fail("expected \"x\" or \"xu\", found " + describe_json(in->value()),
               "\"x\": the network reads the state only; \"xu\": it reads [x; u]");
  } else if (count > 0) {
    node.fail("missing required key \"inputs\"", "add \"inputs\": \"x\" (state only) or \"xu\" (state and input)");
  }
  const Eigen::Index k = net.inputs == NetworkInputs::kX ? n : n + m;
  const std::string k_what = net.inputs == NetworkInputs::kX
                                 ? "inputs \"x\": n = " + std::to_string(n)
                                 : "inputs \"xu\": n + m = " + std::to_string(n + m);
  if (onnx) {
    parse_onnx_network(node, *onnx, k, out_width, net);
    return net;
  }

  net.input_mean = Eigen::VectorXd::Zero(k);
  net.input_std = Eigen::VectorXd::Ones(k);
  if (auto mean = node.find("input_mean")) net.input_mean = mean->vector(k, k_what);
  if (auto sd = node.find("input_std")) {
    net.input_std = sd->vector(k, k_what);
    for (Eigen::Index i = 0; i < k; ++i)
      if (!(net.input_std[i] > 0))
        sd->at(static_cast<std::size_t>(i))
            .fail("expected a standard deviation > 0, found " + std::to_string(net.input_std[i]),
                  "a constant training channel has std 0; store 1 for it (the network then reads v - mean)");
  }

  Eigen::Index width = k;
  for (std::size_t l = 0; l < count; ++l) {
    const JsonNode ln = layers.at(l);
    ln.expect_object();
    ln.warn_unknown_keys({"weight", "bias", "activation", "beta", "negative_slope", "alpha"});
    Layer layer;
    const JsonNode w = ln.at("weight");
    layer.weight = w.matrix(-1, -1, "weight, out x in");
    if (layer.weight.rows() == 0) w.fail("expected a weight with at least one row, found an empty array");
    if (layer.weight.cols() != width) {
      const std::string src = l == 0 ? "the network's input width (" + k_what + ")"
                                     : "the output width of layer " + std::to_string(l - 1) + " (" +
                                           std::to_string(width) + ")";
      w.fail("expected " + plural(width, "column", "columns") + " per row, " + src + "; found " +
                 plural(layer.weight.cols(), "column", "columns"),
             "weight is out x in, row-major, as nn.Linear.weight.tolist(); check \"inputs\" and the layer order");
    }
    if (auto b = ln.find("bias"))
      layer.bias = b->vector(layer.weight.rows(), "one per output of the layer");
    else
      layer.bias = Eigen::VectorXd::Zero(layer.weight.rows());
    const JsonNode act = ln.at("activation");
    const auto a = parse_activation(act.string());
    if (!a)
      act.fail("unknown activation " + describe_json(act.value()) +
                   "; expected identity, tanh, sigmoid, softplus, relu, leaky_relu, elu, silu or gelu",
               "name the layer's activation as docs/checkpoint-format.md does (PyTorch nn.Tanh -> \"tanh\", "
               "nn.LeakyReLU -> \"leaky_relu\")");
    layer.activation = *a;
    layer.activation_param = activation_parameter_default(*a);
    for (const char* key : {"beta", "negative_slope", "alpha"}) {
      const auto node = ln.find(key);
      if (!node) continue;
      const char* own = activation_parameter_name(*a);
      if (!own || std::string(own) != key)
        node->fail(std::string("\"") + key + "\" is not a parameter of activation \"" + activation_name(*a) + "\"",
                   own ? std::string("its parameter is \"") + own + "\"" : "remove the key: this activation has none");
      const double v = node->number();
      const bool ok = *a == Activation::kLeakyRelu ? (v >= 0 && v <= 1) : (v > 0 && std::isfinite(v));
      if (!ok)
        node->fail(std::string("expected ") +
                       (*a == Activation::kLeakyRelu ? "a negative_slope from 0 to 1" : std::string("a finite ") + key + " > 0") +
                       ", found " + describe_json(node->value()),
                   *a == Activation::kLeakyRelu ? "the verifier bounds leaky_relu as a convex, increasing function"
                                                : "PyTorch's defaults: beta 1 (Softplus), alpha 1 (ELU)");
      layer.activation_param = v;
    }
    width = layer.weight.rows();
    net.layers.push_back(std::move(layer));
  }
  if (count > 0 && width != out_width)
    layers.at(count - 1)
        .at("weight")
        .fail("the last layer has " + plural(width, "output", "outputs") + "; expected " +
                  std::to_string(out_width) + " (" + out_what + ")",
              "the network's output width is fixed by the model's dimensions");

  const Eigen::Index ow = count > 0 ? out_width : 0;
  net.output_scale = Eigen::VectorXd::Ones(ow);
  net.output_offset = Eigen::VectorXd::Zero(ow);
  if (auto s = node.find("output_scale")) net.output_scale = s->vector(ow, "one per network output");
  if (auto o = node.find("output_offset")) net.output_offset = o->vector(ow, "one per network output");
  return net;
}

VectorField parse_vector_field(const JsonNode& node, int n, int m) {
  node.expect_object();
  node.warn_unknown_keys({"inputs", "input_mean", "input_std", "layers", "output_scale", "output_offset", "prior",
                          "onnx"});
  if (node.has("onnx"))
    if (auto prior = node.find("prior"))
      prior->fail("\"prior\" cannot be given beside \"onnx\": the graph is the whole vector field",
                  "put the linear prior into the graph (f = A x + B u + c + the network's output)");
  VectorField f;
  f.A0 = Eigen::MatrixXd::Zero(n, n);
  f.B0 = Eigen::MatrixXd::Zero(n, m);
  f.c = Eigen::VectorXd::Zero(n);
  if (auto prior = node.find("prior")) {
    prior->expect_object();
    prior->warn_unknown_keys({"A", "B", "c"});
    if (auto a = prior->find("A")) f.A0 = a->matrix(n, n, "n x n");
    if (auto b = prior->find("B")) {
      // For m = 0, [] and n empty rows both mean the n x 0 matrix.
      if (m == 0 && b->value().is_array() && b->value().empty()) {
      } else {
        f.B0 = b->matrix(n, m, "n x m");
      }
    }
    if (auto c = prior->find("c")) f.c = c->vector(n, "n");
  }
  f.net = parse_network(node, n, m, n, "the vector field has n = " + std::to_string(n) + " outputs", true);
  return f;
}

Metric parse_metric(const JsonNode& node, int n, int m) {
  node.expect_object();
  Metric metric;
  metric.n = n;
  const JsonNode kind = node.at("kind");
  const std::string k = kind.string();
  if (k == "identity") {
    node.warn_unknown_keys({"kind"});
    metric.kind = MetricKind::kIdentity;
  } else if (k == "constant") {
    node.warn_unknown_keys({"kind", "M"});
    metric.kind = MetricKind::kConstant;
    const JsonNode mn = node.at("M");
    Eigen::MatrixXd M = mn.matrix(n, n, "n x n");
    const double scale = M.cwiseAbs().maxCoeff();
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < i; ++j)
        if (std::fabs(M(i, j) - M(j, i)) > 1e-12 * scale) {
          std::ostringstream s;
          s.precision(17);
          s << "expected a symmetric matrix, found M[" << i << "][" << j << "] = " << M(i, j) << " but M[" << j
            << "][" << i << "] = " << M(j, i);
          mn.fail(s.str(), "store (M + M^T) / 2; entries may differ by at most 1e-12 relative");
        }
    M = (M + M.transpose()) / 2;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M, Eigen::EigenvaluesOnly);
    if (!(es.eigenvalues().minCoeff() > 0)) {
      std::ostringstream s;
      s.precision(6);
      s << "expected a positive definite matrix, found smallest eigenvalue " << es.eigenvalues().minCoeff();
      mn.fail(s.str(), "a metric must be positive definite; store L L^T + eps I");
    }
    metric.constant = M;
  } else if (k == "network" || k == "network_full" || k == "dual_network" || k == "dual_network_full") {
    node.warn_unknown_keys({"kind", "eps", "inputs", "input_mean", "input_std", "layers", "output_scale",
                            "output_offset", "onnx"});
    metric.kind = k == "network"        ? MetricKind::kNetwork
                  : k == "network_full" ? MetricKind::kNetworkFull
                  : k == "dual_network" ? MetricKind::kDualNetwork
                                        : MetricKind::kDualNetworkFull;
    const JsonNode eps = node.at("eps");
    metric.eps = eps.number();
    if (!(metric.eps > 0))
      eps.fail("expected eps > 0, found " + eps.value().dump(), "the paper's epsilon_M, e.g. 0.001");
    const bool full = metric.full_factor();
    const Eigen::Index out = full ? n * n : n * (n + 1) / 2;
    const std::string what = full ? "n^2 entries of F, n = " + std::to_string(n)
                                  : "n(n+1)/2 entries of the lower triangle of L, n = " + std::to_string(n);
    metric.net = parse_network(node, n, m, out, what, false);
  } else {
    kind.fail("unknown metric kind " + describe_json(kind.value()) +
                  "; expected identity, constant, network, network_full, dual_network or dual_network_full",
              "see the Metric table of the asnde-checkpoint/1 contract");
  }
  return metric;
}

Box parse_box(const JsonNode& node, long dims, const std::string& what) {
  const std::size_t count = node.expect_array(dims, std::to_string(dims) + " [lo, hi] pairs, one per " + what);
  Box b{Eigen::VectorXd(dims), Eigen::VectorXd(dims)};
  for (std::size_t i = 0; i < count; ++i) {
    const JsonNode pair = node.at(i);
    const Eigen::VectorXd v = pair.vector(2, "[lo, hi]");
    if (!(v[0] <= v[1])) {
      std::ostringstream s;
      s.precision(17);
      s << "expected lo <= hi, found lo = " << v[0] << " > hi = " << v[1];
      pair.fail(s.str(), "write each interval as [lo, hi]");
    }
    b.lo[static_cast<Eigen::Index>(i)] = v[0];
    b.hi[static_cast<Eigen::Index>(i)] = v[1];
  }
  return b;
}

int parse_dim(const JsonNode& node, int min) {
  const long v = node.integer();
  if (v < min || v > kMaxDim)
    node.fail("expected an integer in [" + std::to_string(min) + ", " + std::to_string(kMaxDim) + "], found " +
              node.value().dump());
  return static_cast<int>(v);
}

}  // namespace

Model parse_checkpoint(const nlohmann::json& doc, const std::string& file) {
  const JsonNode root(doc, "", file);
  root.expect_object();
  const JsonNode format = root.at("format");
  const bool v1 = format.value().is_string() && format.value().get<std::string>() == "asnde-checkpoint/1";
  const bool v11 = format.value().is_string() && format.value().get<std::string>() == "asnde-checkpoint/1.1";
  if (!v1 && !v11)
    format.fail("expected \"asnde-checkpoint/1\" (or /1.1), found " + describe_json(format.value()),
                "this toolkit reads the asnde-checkpoint/1 contract; export with examples/python/asnde_export.py");
  // Extensions change which model a file describes (a controller closes the
  // loop; an ONNX graph replaces the layers). A reader that skipped one would
  // audit another model than the file's, so they are never ignored: a /1 file
  // must not hold them (docs/checkpoint-format.md).
  auto refuse_extension = [&](const JsonNode& node, const char* what) {
    node.fail(std::string(what) + " is an asnde-checkpoint/1.1 extension, which an asnde-checkpoint/1 file "
              "must not hold: a reader that ignored it would audit a different model",
              "mark the file \"format\": \"asnde-checkpoint/1.1\" (and use a reader that supports it), or "
              "remove the key");
  };
  if (v1) {
    if (auto c = root.find("controller")) refuse_extension(*c, "a controller network (a closed loop)");
    for (const char* net : {"vector_field", "metric", "controller"})
      if (auto node = root.find(net))
        if (node->value().is_object())
          if (auto onnx = node->find("onnx")) refuse_extension(*onnx, "a network given as an ONNX graph");
  }
  root.warn_unknown_keys({"format", "name", "state_dim", "input_dim", "vector_field", "metric", "certificate",
                          "domain", "metric_bounds", "controller"});

  Model model;
  model.file = file;
  model.name = std::filesystem::path(file).stem().string();
  if (auto name = root.find("name")) model.name = name->string();
  model.n = parse_dim(root.at("state_dim"), 1);
  model.m = parse_dim(root.at("input_dim"), 0);
  const int n = model.n, m = model.m;

  model.f = parse_vector_field(root.at("vector_field"), n, m);
  model.metric = parse_metric(root.at("metric"), n, m);
  if (v1 && model.metric.is_dual())
    root.at("metric").at("kind").fail(std::string("metric kind \"") + metric_kind_name(model.metric.kind) +
                                          "\" is an asnde-checkpoint/1.1 extension, which an asnde-checkpoint/1 "
                                          "file must not hold: a reader of /1 files would misread it",
                                      "mark the file \"format\": \"asnde-checkpoint/1.1\" (asnde_audit.export does)");
  if (auto c = root.find("controller")) {
    // u = k(x) + v: the controller reads the state only and gives the m inputs.
    c->expect_object();
    c->warn_unknown_keys({"inputs", "input_mean", "input_std", "layers", "output_scale", "output_offset", "onnx"});
    if (m == 0)
      c->fail("a controller needs inputs to drive, but input_dim is 0",
              "remove the controller, or give the model its inputs (input_dim = m >= 1)");
    if (auto in = c->find("inputs"))
      if (!(in->value().is_string() && in->value().get<std::string>() == "x"))
        in->fail("expected \"x\": a controller reads the state only, found " + describe_json(in->value()),
                 "write the controller as k(x); the audited input v is added to its output");
    model.controller = parse_network(*c, n, m, m, "the controller has m = " + std::to_string(m) + " outputs", false);
  }
  // The activations after the contract's first version (relu, leaky_relu, elu,
  // silu, gelu, softplus with beta != 1) are 1.1 extensions: a /1 file that
  // used one would be misread by a /1 reader.
  if (v1) {
    auto check_layers = [&](const Network& net, const char* key) {
      for (std::size_t l = 0; l < net.layers.size(); ++l) {
        const Layer& layer = net.layers[l];
        if (activation_in_format_1(layer.activation, layer.activation_param)) continue;
        const JsonNode ln = root.at(key).at("layers").at(l);
        const std::string what = layer.activation == Activation::kSoftplus
                                     ? "softplus with beta " + describe_json(ln.at("beta").value())
                                     : std::string("activation \"") + activation_name(layer.activation) + "\"";
        ln.at(layer.activation == Activation::kSoftplus ? "beta" : "activation")
            .fail(what + " is an asnde-checkpoint/1.1 extension, which an asnde-checkpoint/1 file must not hold: "
                         "a reader of /1 files would misread it",
                  "mark the file \"format\": \"asnde-checkpoint/1.1\" (asnde_audit.export does)");
      }
    };
    check_layers(model.f.net, "vector_field");
    if (model.metric.is_network()) check_layers(model.metric.net, "metric");
  }

  const JsonNode cert = root.at("certificate");
  cert.expect_object();
  cert.warn_unknown_keys({"lambda", "E"});
  const JsonNode lambda = cert.at("lambda");
  model.lambda = lambda.number();
  if (!(model.lambda > 0))
    lambda.fail("expected lambda > 0, found " + lambda.value().dump(),
                "lambda is the contraction rate the model claims (the paper suggests 0.05 to 0.5)");
  model.E = Eigen::MatrixXd::Identity(n, n);
  if (auto e = cert.find("E")) {
    model.E = e->matrix(n, -1, "n x r, one row per state");
    if (model.E.cols() == 0) e->fail("expected at least one column in E, found none", "omit E for the identity");
  }

  const JsonNode domain = root.at("domain");
  domain.expect_object();
  domain.warn_unknown_keys({"x", "u", "udot"});
  model.domain.x = parse_box(domain.at("x"), n, "state");
  auto empty_ok = [&](const char* key) -> Box {
    auto node = domain.find(key);
    if (m == 0 && (!node || (node->value().is_array() && node->value().empty())))
      return Box{Eigen::VectorXd(0), Eigen::VectorXd(0)};
    if (!node) node = domain.at(key);  // throws: missing required key
    return parse_box(*node, m, "input");
  };
  model.domain.u = empty_ok("u");
  model.domain.udot = empty_ok("udot");

  if (auto mb = root.find("metric_bounds")) {
    mb->expect_object();
    mb->warn_unknown_keys({"m_lo", "m_hi"});
    for (const char* key : {"m_lo", "m_hi"}) {
      if (auto v = mb->find(key)) {
        const double d = v->number();
        if (!(d > 0)) v->fail(std::string("expected ") + key + " > 0, found " + v->value().dump());
        (std::string(key) == "m_lo" ? model.m_lo : model.m_hi) = d;
      }
    }
    if (model.m_lo && model.m_hi && *model.m_lo > *model.m_hi)
      mb->fail("expected m_lo <= m_hi, found m_lo = " + std::to_string(*model.m_lo) +
               " > m_hi = " + std::to_string(*model.m_hi));
  }
  return model;
}

void override_domain(Model& model, const nlohmann::json& doc, const std::string& file, const std::string& path) {
  const JsonNode domain(doc, path, file);
  domain.expect_object();
  domain.warn_unknown_keys({"x", "u", "udot"});
  bool any = false;
  if (auto x = domain.find("x")) model.domain.x = parse_box(*x, model.n, "state"), any = true;
  if (model.m > 0) {
    if (auto u = domain.find("u")) model.domain.u = parse_box(*u, model.m, "input"), any = true;
    if (auto v = domain.find("udot")) model.domain.udot = parse_box(*v, model.m, "input"), any = true;
  }
  if (!any)
    domain.fail("expected at least one of x, u, udot",
                "give the box to audit on, e.g. {\"x\": [[-1, 1], [-2, 2]]} (the parts left out stay the checkpoint's)");
  model.domain_overridden = true;
}

void override_domain(Model& model, const std::string& spec, const std::string& flag) {
  const std::size_t first = spec.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && spec[first] == '{') {
    override_domain(model, parse_json_text(spec, flag), flag, "");
    return;
  }
  const nlohmann::json doc = parse_json_file(spec);
  if (doc.is_object() && doc.contains("domain") && doc.contains("format"))
    override_domain(model, doc.at("domain"), spec, "/domain");  // a checkpoint: its domain
  else
    override_domain(model, doc, spec, "");
}

Model load_checkpoint(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file, "", "cannot open the checkpoint for reading", "check the path and the permissions");
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  Model model = parse_checkpoint(parse_json_text(text, file), file);
  model.sha256 = model_sha256(model, text);
  return model;
}

std::string model_sha256(const Model& model, const std::string& text) {
  std::string graphs;
  auto add = [&](const Network& net, const char* key) {
    if (net.onnx) graphs += std::string("onnx /") + key + " " + net.onnx->sha256 + "\n";
  };
  add(model.f.net, "vector_field");
  add(model.metric.net, "metric");
  add(model.controller, "controller");
  if (graphs.empty()) return sha256_hex(text);
  return sha256_hex(text + "\n" + graphs);
}

}  // namespace asnde
