// asnde_audit._core: the toolkit in-process for Python (pybind11). The same
// library calls the command-line tool makes, returning numpy arrays and the
// documents the tool writes (asnde-audit/1, asnde-worst/1, asnde-cert/1,
// asnde-full-audit/1) as Python dicts, so that a training loop audits its
// model without files. Work runs without the GIL; a verifier run polls for
// Ctrl-C after every round.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include "asnde/version.hpp"
#include "models/checkpoint.hpp"
#include "models/error.hpp"
#include "models/residual.hpp"
#include "models/sha256.hpp"
#include "reports/audit_json.hpp"
#include "reports/cert_json.hpp"
#include "reports/full_audit.hpp"
#include "reports/worst_json.hpp"
#include "sampling/sample_audit.hpp"
#include "sampling/sampler.hpp"
#include "verify/branch_and_bound.hpp"
#include "verify/max_bound.hpp"
#include "verify/region.hpp"
#include "verify/worst_case.hpp"

namespace py = pybind11;
using namespace asnde;

namespace {

/// A loaded, validated model. Immutable once made; shared by the calls that use it.
struct Checkpoint {
  std::shared_ptr<const Model> model;
};

/// A Python object that json.dumps accepts -> nlohmann::json (via the text).
nlohmann::json to_json(const py::object& obj, const std::string& what) {
  if (py::isinstance<py::str>(obj)) {
    const std::string text = obj.cast<std::string>();
    try {
      return nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
      throw InputError(what, "", std::string("not valid JSON: ") + e.what(), "pass a dict or JSON text");
    }
  }
  const std::string text = py::module_::import("json").attr("dumps")(obj, py::arg("allow_nan") = false).cast<std::string>();
  return nlohmann::json::parse(text);
}

/// nlohmann::json -> the Python object json.loads makes of its text.
py::object to_python(const nlohmann::json& doc) {
  return py::module_::import("json").attr("loads")(doc.dump());
}

Checkpoint make_checkpoint(Model model) { return Checkpoint{std::make_shared<const Model>(std::move(model))}; }

Checkpoint with_domain(const Checkpoint& ckpt, const py::object& domain) {
  Model m = *ckpt.model;
  if (py::isinstance<py::str>(domain))
    override_domain(m, domain.cast<std::string>(), "domain");
  else
    override_domain(m, to_json(domain, "domain"), "domain", "");
  return make_checkpoint(std::move(m));
}

py::dict domain_dict(const Model& m) {
  auto ranges = [](const Box& b) {
    py::list out;
    for (Eigen::Index i = 0; i < b.size(); ++i) {
      py::list pair;
      pair.append(b.lo(i));
      pair.append(b.hi(i));
      out.append(pair);
    }
    return out;
  };
  py::dict d;
  d["x"] = ranges(m.domain.x);
  d["u"] = ranges(m.domain.u);
  d["udot"] = ranges(m.domain.udot);
  return d;
}

/// Points as an (N, n + 2m) or (N, n + m) float64 array (udot 0 when absent).
Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> points_of(const Model& model,
                                                                                   const py::array& z_in) {
  const auto z = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(z_in);
  if (!z || z.ndim() != 2)
    throw InputError("Z", "", "expected a 2-D array of points, one per row",
                     "pass an (N, n + 2m) array of (x, u, udot) rows, or (N, n + m) with udot = 0");
  const int n = model.n, m = model.m;
  const auto cols = static_cast<int>(z.shape(1));
  if (cols != n + 2 * m && cols != n + m)
    throw InputError("Z", "", "expected " + std::to_string(n + 2 * m) + " columns (x, u, udot) or " +
                                  std::to_string(n + m) + " (x, u), found " + std::to_string(cols),
                     "the model has n = " + std::to_string(n) + " states and m = " + std::to_string(m) + " inputs");
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> out =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>::Zero(z.shape(0), n + 2 * m);
  auto r = z.unchecked<2>();
  for (py::ssize_t i = 0; i < z.shape(0); ++i)
    for (int j = 0; j < cols; ++j) {
      const double v = r(i, j);
      if (!std::isfinite(v))
        throw InputError("Z", "row " + std::to_string(i) + ", column " + std::to_string(j),
                         "expected a finite number", "drop or fix the point");
      out(i, j) = v;
    }
  return out;
}

py::dict py_evaluate(const Checkpoint& ckpt, const py::array& z_in, int threads, bool drop_dmdu_udot) {
  const Model& model = *ckpt.model;
  const auto z = points_of(model, z_in);
  const py::ssize_t count = z.rows();
  const int n = model.n, m = model.m;
  const ResidualEvaluator eval(model, EvalOptions{drop_dmdu_udot, {}});
  py::array_t<double> f({count, py::ssize_t(n)}), A({count, py::ssize_t(n), py::ssize_t(n)}),
      B({count, py::ssize_t(n), py::ssize_t(m)}), M({count, py::ssize_t(n), py::ssize_t(n)}),
      Mdot({count, py::ssize_t(n), py::ssize_t(n)}), S({count, py::ssize_t(n), py::ssize_t(n)}),
      W({model.metric.is_dual() ? count : 0, py::ssize_t(n), py::ssize_t(n)});
  const bool dual = model.metric.is_dual();
  py::array_t<double> r(count), eig_min(count), eig_max(count), cond(count), b_u(count), b_w(count), rate(count);
  {
    auto fw = f.mutable_unchecked<2>();
    auto Aw = A.mutable_unchecked<3>(), Bw = B.mutable_unchecked<3>(), Mw = M.mutable_unchecked<3>(),
         Dw = Mdot.mutable_unchecked<3>(), Sw = S.mutable_unchecked<3>(), Ww = W.mutable_unchecked<3>();
    auto rw = r.mutable_unchecked<1>(), lo = eig_min.mutable_unchecked<1>(), hi = eig_max.mutable_unchecked<1>(),
         cw = cond.mutable_unchecked<1>(), bu = b_u.mutable_unchecked<1>(), bw = b_w.mutable_unchecked<1>(),
         ra = rate.mutable_unchecked<1>();
    py::gil_scoped_release release;
    // Each point is written by one thread into its own rows: the result does not
    // depend on the thread count.
#pragma omp parallel for schedule(dynamic, 64) num_threads(resolve_threads(threads))
    for (py::ssize_t i = 0; i < count; ++i) {
      const PointDetail d = eval.detail(z.row(i).data());
      const PointSummary s = eval.summarize(d);
      // A dual metric's detail holds W (and Wdot, the dual S): M is its inverse.
      const Eigen::MatrixXd Mtrue = dual ? Eigen::MatrixXd(d.M.inverse()) : d.M;
      for (int a = 0; a < n; ++a) {
        fw(i, a) = d.f(a);
        for (int b = 0; b < n; ++b) {
          Aw(i, a, b) = d.A(a, b);
          Mw(i, a, b) = Mtrue(a, b);
          if (dual) Ww(i, a, b) = d.M(a, b);
          Dw(i, a, b) = d.Mdot(a, b);
          Sw(i, a, b) = d.S(a, b);
        }
        for (int b = 0; b < m; ++b) Bw(i, a, b) = d.B(a, b);
      }
      rw(i) = s.r, lo(i) = s.metric_eig_min, hi(i) = s.metric_eig_max, cw(i) = s.metric_cond;
      bu(i) = s.b_u, bw(i) = s.b_w, ra(i) = s.rate;
    }
  }
  py::dict out;
  out["f"] = f, out["A"] = A, out["B"] = B, out["M"] = M, out["Mdot"] = Mdot, out["S"] = S, out["r"] = r;
  out["metric_eig_min"] = eig_min, out["metric_eig_max"] = eig_max, out["metric_cond"] = cond;
  out["b_u"] = b_u, out["b_w"] = b_w, out["rate"] = rate;
  if (dual) out["W"] = W;
  return out;
}

py::object py_sample(const Checkpoint& ckpt, const std::string& method, std::size_t points, long grid, double shell,
                  std::size_t shell_points, const std::string& hull, std::size_t hull_points, std::uint64_t seed,
                  int threads, bool drop_dmdu_udot) {
  SampleAuditConfig c;
  if (method == "sobol") {
    c.method = SampleAuditConfig::Method::kSobol;
  } else if (method == "uniform") {
    c.method = SampleAuditConfig::Method::kUniform;
  } else if (method == "grid") {
    c.method = SampleAuditConfig::Method::kGrid;
    if (grid <= 0) throw InputError("grid", "", "method='grid' needs grid = points per axis > 0");
    c.grid_per_axis = grid;
  } else {
    throw InputError("method", "", "expected 'sobol', 'uniform' or 'grid', found '" + method + "'");
  }
  if (c.method != SampleAuditConfig::Method::kGrid && points == 0)
    throw InputError("points", "", "expected at least one point, found 0");
  if (!(shell >= 0 && std::isfinite(shell))) throw InputError("shell", "", "expected a finite number >= 0");
  c.count = points, c.shell_delta = shell, c.shell_count = shell_points;
  c.hull_csv = hull, c.hull_count = hull_points, c.seed = seed, c.threads = threads;
  c.drop_dMdu_udot = drop_dmdu_udot;
  SampleAudit audit;
  {
    py::gil_scoped_release release;
    audit = run_sample_audit(*ckpt.model, c);
  }
  return to_python(sample_audit_json(*ckpt.model, audit));
}

Bounder bounder_of(const std::string& name) {
  const std::optional<Bounder> b = parse_bounder(name);
  if (!b) throw InputError("bounder", "", "expected 'affine', 'interval' or 'best', found '" + name + "'");
  return *b;
}

py::object py_search(const Checkpoint& ckpt, const std::string& method, double time_limit, std::uint64_t seed,
                  std::size_t seed_points, int starts, int random_starts, long nlopt_evals, double shell, int threads,
                  bool prove, double rel_tol, double abs_tol, std::size_t prove_boxes, const std::string& bounder,
                  bool drop_dmdu_udot) {
  const Model& model = *ckpt.model;
  SearchConfig c;
  c.method = method == "portfolio" ? SearchConfig::Method::kPortfolio
             : method == "ipopt"   ? SearchConfig::Method::kIpopt
             : method == "direct"  ? SearchConfig::Method::kDirect
             : method == "mlsl"    ? SearchConfig::Method::kMlsl
                                   : throw InputError("method", "", "expected 'portfolio', 'ipopt', 'direct' or "
                                                                    "'mlsl', found '" + method + "'");
  if (!(time_limit >= 0 && std::isfinite(time_limit)))
    throw InputError("time_limit", "", "expected a finite number of seconds >= 0 (0: none)");
  c.seed = seed, c.seed_points = seed_points, c.top_starts = starts, c.random_starts = random_starts;
  c.nlopt_max_evals = nlopt_evals, c.shell_delta = shell, c.threads = threads, c.drop_dMdu_udot = drop_dmdu_udot;
  MaxBoundConfig pc;
  pc.rel_tol = rel_tol, pc.abs_tol = abs_tol, pc.max_boxes = prove_boxes, pc.threads = threads;
  pc.bounder = bounder_of(bounder);
  pc.options = EvalOptions{drop_dmdu_udot, {}};
  // As on the command line: with prove, the time limit is the whole run's, a
  // quarter of it for the search.
  c.time_limit = prove && time_limit > 0 ? time_limit / 4 : time_limit;
  SearchResult res;
  std::optional<MaxBoundResult> proof;
  {
    py::gil_scoped_release release;
    res = worst_case_search(model, c);
    if (prove) {
      pc.time_limit = time_limit > 0 ? std::max(1e-3, time_limit - res.wall_s) : 0;
      proof = prove_max_r(model, res.box, res.argmax, pc);
      adopt_best_point(model, res, proof->argmax, "proof");
    }
  }
  return to_python(worst_case_json(model, res, proof ? &*proof : nullptr));
}

/// Ctrl-C during a verifier run: polled between rounds (VerifyConfig::
/// stop_requested) with the GIL taken; the first pending Python exception is
/// kept and raised once the run has returned.
class InterruptPoll {
 public:
  std::function<bool()> hook() {
    return [this] {
      if (error_) return true;
      py::gil_scoped_acquire acquire;
      if (PyErr_CheckSignals() == 0) return false;
      error_ = std::make_unique<py::error_already_set>();
      return true;
    };
  }
  /// Raises the kept exception, if any (with the GIL held).
  void raise_if_interrupted() {
    if (error_) throw std::move(*error_);
  }

 private:
  std::unique_ptr<py::error_already_set> error_;
};

py::object py_verify(const Checkpoint& ckpt, std::size_t max_boxes, double time_limit, const std::string& bounder,
                  double min_width, std::size_t batch, int threads, const std::string& region_kind,
                  const std::string& data, int cells, int dilate, bool boxes, bool drop_dmdu_udot) {
  const Model& model = *ckpt.model;
  VerifyConfig c;
  if (!(time_limit >= 0 && std::isfinite(time_limit)))
    throw InputError("time_limit", "", "expected a finite number of seconds >= 0 (0: none)");
  if (!(min_width > 0 && std::isfinite(min_width))) throw InputError("min_width", "", "expected a number > 0");
  if (batch == 0) throw InputError("batch", "", "expected a batch of at least one box");
  c.max_boxes = max_boxes, c.time_limit = time_limit, c.bounder = bounder_of(bounder), c.min_width = min_width;
  c.batch = batch, c.threads = threads, c.drop_dMdu_udot = drop_dmdu_udot;
  InterruptPoll poll;
  c.stop_requested = poll.hook();
  Region region;
  if (region_kind == "box") {
    if (!data.empty()) throw InputError("data", "", "data is only read with region='tube'");
    region = box_region(model);
  } else if (region_kind == "tube") {
    if (data.empty()) throw InputError("data", "", "region='tube' needs the observed points", "pass data='DATA.csv'");
    region = tube_region_from_csv(model, data, cells, dilate, nullptr);
  } else {
    throw InputError("region", "", "expected 'box' or 'tube', found '" + region_kind + "'");
  }
  VerifyResult res;
  {
    py::gil_scoped_release release;
    res = asnde::verify(model, region, c);
  }
  poll.raise_if_interrupted();
  std::ostringstream out;
  write_cert(out, model, res, boxes);
  return py::module_::import("json").attr("loads")(out.str());
}

py::object py_audit(const Checkpoint& ckpt, const std::string& preset, std::uint64_t seed, int threads,
                 std::size_t samples, double search_time, double verify_time, std::size_t verify_boxes,
                 std::optional<bool> prove_max, bool run_search, bool run_verify, bool run_invariance, bool run_rate,
                 bool run_slice, const std::string& data, const std::string& region_kind, bool no_time_limits) {
  const Model& model = *ckpt.model;
  if (preset != "quick" && preset != "default" && preset != "thorough")
    throw InputError("preset", "", "expected 'quick', 'default' or 'thorough', found '" + preset + "'");
  FullAuditConfig c = FullAuditConfig::preset_config(preset, model);
  if (region_kind != "box" && region_kind != "tube")
    throw InputError("region", "", "expected 'box' or 'tube', found '" + region_kind + "'");
  if (region_kind == "tube" && data.empty())
    throw InputError("region", "", "region='tube' needs the observed points", "pass data='DATA.csv'");
  c.sample.hull_csv = data;
  c.tube = region_kind == "tube";
  c.tube_csv = data;
  if (samples) c.sample.count = samples;
  if (search_time >= 0) c.search.time_limit = search_time;
  if (verify_time >= 0) c.verify.time_limit = verify_time;
  if (verify_boxes) c.verify.max_boxes = verify_boxes;
  if (prove_max) c.prove_max = *prove_max;
  if (no_time_limits)
    c.search.time_limit = c.verify.time_limit = c.rate.verify.time_limit = c.invariance.time_limit =
        c.max_bound.time_limit = 0;
  c.run_search = run_search, c.run_verify = run_verify, c.run_invariance = run_invariance;
  c.run_rate = run_rate && run_verify, c.run_slice = c.run_slice && run_slice;
  c.sample.seed = c.search.seed = c.invariance.seed = seed;
  c.sample.threads = c.search.threads = c.verify.threads = c.rate.verify.threads = c.max_bound.threads = threads;
  InterruptPoll poll;
  c.verify.stop_requested = c.rate.verify.stop_requested = poll.hook();
  FullAudit result;
  {
    py::gil_scoped_release release;
    result = run_full_audit(model, c);
  }
  poll.raise_if_interrupted();
  // The card, with the parts' documents inline (no files: `files` is empty).
  py::dict doc = to_python(full_audit_json(model, result, nlohmann::json::object()));
  py::dict parts;
  parts["sample"] = to_python(sample_audit_json(model, result.sample));
  if (result.search) parts["search"] = to_python(worst_case_json(model, *result.search));
  if (result.verify) {
    std::ostringstream out;
    write_cert(out, model, *result.verify, false);
    parts["verify"] = py::module_::import("json").attr("loads")(out.str());
  }
  doc["parts"] = parts;
  return doc;
}

}  // namespace

PYBIND11_MODULE(_core, mod) {
  mod.doc() = "asnde-audit's library in-process (see the asnde_audit package for the documented API)";
  mod.attr("__version__") = ASNDE_VERSION;

  static py::exception<InputError> input_error(mod, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(input_error.ptr(), e.what());
    } catch (const InternalError& e) {
      PyErr_SetString(PyExc_RuntimeError, (std::string("internal error in asnde-audit (a bug; please report it): ") +
                                           e.what()).c_str());
    }
  });

  py::class_<Checkpoint>(mod, "Checkpoint")
      .def_static(
          "load",
          [](const std::string& path, const py::object& domain) {
            Checkpoint c = make_checkpoint(load_checkpoint(path));
            return domain.is_none() ? c : with_domain(c, domain);
          },
          py::arg("path"), py::arg("domain") = py::none())
      .def_static(
          "from_json",
          [](const py::object& doc, const std::string& name) {
            // The checkpoint's SHA-256 is that of the text a file holding it
            // would have (the export writes this text and a newline).
            const std::string text =
                py::isinstance<py::str>(doc)
                    ? doc.cast<std::string>()
                    : py::module_::import("json").attr("dumps")(doc, py::arg("allow_nan") = false).cast<std::string>() +
                          "\n";
            nlohmann::json parsed;
            try {
              parsed = nlohmann::json::parse(text);
            } catch (const nlohmann::json::parse_error& e) {
              throw InputError(name, "", std::string("not valid JSON: ") + e.what());
            }
            Model m = parse_checkpoint(parsed, name);
            m.sha256 = model_sha256(m, text);
            return make_checkpoint(std::move(m));
          },
          py::arg("doc"), py::arg("name") = "<memory>")
      .def("with_domain", &with_domain, py::arg("domain"))
      .def_property_readonly("n", [](const Checkpoint& c) { return c.model->n; })
      .def_property_readonly("m", [](const Checkpoint& c) { return c.model->m; })
      .def_property_readonly("name", [](const Checkpoint& c) { return c.model->name; })
      .def_property_readonly("file", [](const Checkpoint& c) { return c.model->file; })
      .def_property_readonly("sha256", [](const Checkpoint& c) { return c.model->sha256; })
      .def_property_readonly("lam", [](const Checkpoint& c) { return c.model->lambda; })
      .def_property_readonly("closed_loop", [](const Checkpoint& c) { return c.model->closed_loop(); })
      .def_property_readonly("metric_kind", [](const Checkpoint& c) { return metric_kind_name(c.model->metric.kind); })
      .def_property_readonly("domain", [](const Checkpoint& c) { return domain_dict(*c.model); })
      .def_property_readonly("domain_overridden", [](const Checkpoint& c) { return c.model->domain_overridden; })
      .def("__repr__", [](const Checkpoint& c) {
        return "<asnde_audit.Checkpoint '" + c.model->name + "' n=" + std::to_string(c.model->n) +
               " m=" + std::to_string(c.model->m) + ">";
      });

  mod.def("evaluate", &py_evaluate, py::arg("checkpoint"), py::arg("Z"), py::arg("threads") = 0,
          py::arg("drop_dmdu_udot") = false);
  mod.def("sample", &py_sample, py::arg("checkpoint"), py::arg("method") = "sobol", py::arg("points") = 65536,
          py::arg("grid") = 0, py::arg("shell") = 0.0, py::arg("shell_points") = 0, py::arg("hull") = "",
          py::arg("hull_points") = 0, py::arg("seed") = 0, py::arg("threads") = 0,
          py::arg("drop_dmdu_udot") = false);
  mod.def("search", &py_search, py::arg("checkpoint"), py::arg("method") = "portfolio", py::arg("time_limit") = 0.0,
          py::arg("seed") = 0, py::arg("seed_points") = 16384, py::arg("starts") = 12, py::arg("random_starts") = 4,
          py::arg("nlopt_evals") = 20000, py::arg("shell") = 0.0, py::arg("threads") = 0, py::arg("prove") = false,
          py::arg("rel_tol") = 1e-3, py::arg("abs_tol") = 0.0, py::arg("prove_boxes") = 10000000,
          py::arg("bounder") = "affine", py::arg("drop_dmdu_udot") = false);
  mod.def("verify", &py_verify, py::arg("checkpoint"), py::arg("max_boxes") = 200000, py::arg("time_limit") = 60.0,
          py::arg("bounder") = "affine", py::arg("min_width") = 1e-6, py::arg("batch") = 256, py::arg("threads") = 0,
          py::arg("region") = "box", py::arg("data") = "", py::arg("cells") = 16, py::arg("dilate") = 1,
          py::arg("boxes") = false, py::arg("drop_dmdu_udot") = false);
  mod.def("audit", &py_audit, py::arg("checkpoint"), py::arg("preset") = "default", py::arg("seed") = 0,
          py::arg("threads") = 0, py::arg("samples") = 0, py::arg("search_time") = -1.0,
          py::arg("verify_time") = -1.0, py::arg("verify_boxes") = 0, py::arg("prove_max") = py::none(),
          py::arg("run_search") = true, py::arg("run_verify") = true, py::arg("run_invariance") = true,
          py::arg("run_rate") = true, py::arg("run_slice") = true, py::arg("data") = "", py::arg("region") = "box",
          py::arg("no_time_limits") = false);
}
