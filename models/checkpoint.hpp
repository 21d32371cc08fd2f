#pragma once
// The model being audited, loaded from an `asnde-checkpoint/1` file
// (../shared/checkpoint-format.md; the choices where the contract is silent are
// in docs/checkpoint-notes.md):
//
//   x' = f(x, u) = A0 x + B0 u + c + network(x or [x; u])
//   M(x, u)        see metric.hpp
//   S = Mdot + A^T M + M A + 2 lambda M,   A = df/dx
//
// With a `controller` k (asnde-checkpoint/1.1) the model is the closed loop
// u = k(x) + v: the audited input is v (the domain's u and udot are v's ranges
// and its rate's), f and M see u, A = f_x + f_u dk/dx, and dM/dx carries the
// controller too (residual_impl.hpp).
//
// Every value is validated on load; any problem throws InputError naming the file
// and the JSON path.
#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>

#include "models/metric.hpp"
#include "models/network.hpp"

namespace asnde {

/// An axis-aligned box: lo(i) <= hi(i).
struct Box {
  Eigen::VectorXd lo, hi;
  Eigen::Index size() const { return lo.size(); }
  Eigen::VectorXd center() const { return (lo + hi) / 2; }
  Eigen::VectorXd width() const { return hi - lo; }
  bool contains(const Eigen::VectorXd& z) const {
    return ((z.array() >= lo.array()) && (z.array() <= hi.array())).all();
  }
};

struct VectorField {
  Eigen::MatrixXd A0;  ///< n x n prior state matrix (zero if absent)
  Eigen::MatrixXd B0;  ///< n x m prior input matrix
  Eigen::VectorXd c;   ///< n prior offset
  Network net;         ///< may be empty: the prior alone
};

struct Domain {
  Box x, u, udot;
  /// The box over z = (x, u, udot), of dimension n + 2m.
  Box joint() const;
};

struct Model {
  std::string file;    ///< where it was loaded from
  std::string name;    ///< `name`, or the file stem
  std::string sha256;  ///< model_sha256: of the file's bytes (and of its ONNX graphs')
  int n = 0;           ///< state dimension
  int m = 0;           ///< input dimension
  VectorField f;
  /// The learned controller k(x) (inputs "x", m outputs) of a closed loop
  /// u = k(x) + v; empty for an open loop.
  Network controller;
  Metric metric;
  double lambda = 0.0;  ///< the certified contraction rate
  Eigen::MatrixXd E;    ///< n x r disturbance injection
  Domain domain;
  /// True when `domain` is not the file's but one given with --domain
  /// (override_domain): outputs say so, and recheck takes the certificate's.
  bool domain_overridden = false;
  std::optional<double> m_lo, m_hi;  ///< `metric_bounds`: training targets only

  /// Dimension of a point z = (x, u, udot); in a closed loop u is v, the
  /// exogenous input added to the controller's k(x).
  int point_dim() const { return n + 2 * m; }
  bool closed_loop() const { return !controller.empty(); }
  /// True when any network is an ONNX graph.
  bool uses_graph() const { return f.net.is_graph() || metric.net.is_graph() || controller.is_graph(); }
};

/// The model's identity in certificates and state files: the SHA-256 of the
/// checkpoint's bytes `text`; when networks are ONNX graphs, of the bytes, a
/// newline, and a line "onnx /KEY SHA256" per graph (vector_field, metric,
/// controller, in that order), so that a certificate names the graphs too.
std::string model_sha256(const Model& model, const std::string& text);

/// Loads and validates a checkpoint file.
Model load_checkpoint(const std::string& file);

/// Audits the model on another box: `spec` is a domain object as in a checkpoint
/// ({"x": [[lo, hi], ...], "u": ..., "udot": ...}; the parts given replace the
/// checkpoint's, the others stay), as JSON text or the path of a JSON file that
/// holds one (or a checkpoint, whose domain is taken). Errors name `flag` (or the
/// file) and the JSON path; exit 2.
void override_domain(Model& model, const std::string& spec, const std::string& flag = "--domain");
/// The same from a parsed domain object (recheck: the certificate's); `file`
/// names it in errors.
void override_domain(Model& model, const nlohmann::json& domain, const std::string& file, const std::string& path);

/// Validates a parsed document; `file` names it in errors.
Model parse_checkpoint(const nlohmann::json& doc, const std::string& file);

}  // namespace asnde
