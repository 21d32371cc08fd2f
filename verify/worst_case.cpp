#include "verify/worst_case.hpp"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <nlopt.h>
#include <omp.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <numeric>
#include <sstream>

#include <nlohmann/json.hpp>

#include "models/batched_residual.hpp"
#include "models/error.hpp"
#include "sampling/point_set.hpp"
#include "verify/contraction_objective.hpp"

namespace asnde {

const char* SearchConfig::method_name(Method m) {
  switch (m) {
    case Method::kIpopt: return "ipopt";
    case Method::kDirect: return "direct";
    case Method::kMlsl: return "mlsl";
    case Method::kPortfolio: return "portfolio";
  }
  return "?";
}

namespace {

using Clock = std::chrono::steady_clock;

// ---------------------------------------------------------------------------
// The Ipopt problem: variables w = (z, v), minimize -v^T S(z) v s.t. v^T v = 1.
class SearchNlp : public Ipopt::TNLP {
 public:
  SearchNlp(const ContractionObjective& obj, const Box& box, Eigen::VectorXd z0, Eigen::VectorXd v0)
      : obj_(obj), box_(box), z0_(std::move(z0)), v0_(std::move(v0)), d_(obj.point_dim()), nv_(obj.n()) {}

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = d_ + nv_;
    m = 1;
    nnz_jac_g = nv_;
    nnz_h_lag = 0;
    index_style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index, Ipopt::Number* g_l,
                       Ipopt::Number* g_u) override {
    for (int k = 0; k < d_; ++k) x_l[k] = box_.lo[k], x_u[k] = box_.hi[k];
    // |v_i| <= 1 on the sphere; the bounds +-2 never bind and keep Ipopt's steps sane.
    for (int k = 0; k < nv_; ++k) x_l[d_ + k] = -2.0, x_u[d_ + k] = 2.0;
    g_l[0] = g_u[0] = 1.0;
    return true;
  }
  bool get_starting_point(Ipopt::Index, bool init_x, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*,
                          Ipopt::Index, bool, Ipopt::Number*) override {
    if (init_x) {
      for (int k = 0; k < d_; ++k) x[k] = z0_[k];
      for (int k = 0; k < nv_; ++k) x[d_ + k] = v0_[k];
    }
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* w, bool new_x, Ipopt::Number& obj) override {
    update(w, new_x, false);
    obj = -phi_;
    return std::isfinite(phi_);
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* w, bool new_x, Ipopt::Number* grad) override {
    update(w, new_x, true);
    for (int k = 0; k < d_ + nv_; ++k) grad[k] = -grad_[static_cast<std::size_t>(k)];
    return std::isfinite(phi_);
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* w, bool, Ipopt::Index, Ipopt::Number* g) override {
    double s = 0;
    for (int k = 0; k < nv_; ++k) s += w[d_ + k] * w[d_ + k];
    g[0] = s;
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* w, bool, Ipopt::Index, Ipopt::Index, Ipopt::Index* iRow,
                  Ipopt::Index* jCol, Ipopt::Number* values) override {
    if (!values) {
      for (int k = 0; k < nv_; ++k) iRow[k] = 0, jCol[k] = d_ + k;
    } else {
      for (int k = 0; k < nv_; ++k) values[k] = 2.0 * w[d_ + k];
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index, const Ipopt::Number* w, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*,
                         Ipopt::Number, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    z_ = Eigen::Map<const Eigen::VectorXd>(w, d_);
    v_ = Eigen::Map<const Eigen::VectorXd>(w + d_, nv_);
  }

  const Eigen::VectorXd& z() const { return z_; }
  const Eigen::VectorXd& v() const { return v_; }
  long f_evals = 0, g_evals = 0;

 private:
  void update(const double* w, bool new_x, bool need_grad) {
    if (new_x || w_.empty() || !std::equal(w_.begin(), w_.end(), w)) {
      w_.assign(w, w + d_ + nv_);
      have_grad_ = false;
      have_phi_ = false;
    }
    if (need_grad && !have_grad_) {
      grad_.resize(static_cast<std::size_t>(d_ + nv_));
      phi_ = obj_.value_and_gradient(w, w + d_, grad_.data(), grad_.data() + d_);
      have_grad_ = have_phi_ = true;
      ++g_evals;
    } else if (!have_phi_) {
      phi_ = obj_.value(w, w + d_);
      have_phi_ = true;
      ++f_evals;
    }
  }

  const ContractionObjective& obj_;
  const Box& box_;
  Eigen::VectorXd z0_, v0_, z_, v_;
  int d_, nv_;
  std::vector<double> w_, grad_;
  double phi_ = 0;
  bool have_grad_ = false, have_phi_ = false;
};

const char* ipopt_status_name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option: return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    default: return "Ipopt_Internal_Error";
  }
}

struct LocalSolve {
  Eigen::VectorXd z, v;
  std::string status;
  int iterations = 0;
  long f_evals = 0, g_evals = 0;
};

Ipopt::SmartPtr<Ipopt::IpoptApplication> make_app(double tol, int max_iter, double cpu_limit) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("hessian_approximation", "limited-memory");
  app->Options()->SetNumericValue("tol", tol);
  app->Options()->SetIntegerValue("max_iter", max_iter);
  if (cpu_limit > 0) app->Options()->SetNumericValue("max_cpu_time", cpu_limit);
  return app;
}

LocalSolve solve_ipopt(const ContractionObjective& obj, const Box& box, const Eigen::VectorXd& z0,
                       const Eigen::VectorXd& v0, const SearchConfig& cfg, double cpu_limit) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = make_app(cfg.tolerance, cfg.max_iterations, cpu_limit);
  LocalSolve out;
  if (app->Initialize() != Ipopt::Solve_Succeeded) throw InternalError("Ipopt failed to initialize");
  Ipopt::SmartPtr<SearchNlp> nlp = new SearchNlp(obj, box, z0, v0);
  const Ipopt::ApplicationReturnStatus st = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp)));
  out.status = ipopt_status_name(st);
  if (Ipopt::IsValid(app->Statistics())) out.iterations = app->Statistics()->IterationCount();
  out.f_evals = nlp->f_evals;
  out.g_evals = nlp->g_evals;
  out.z = nlp->z().size() ? nlp->z() : z0;
  out.v = nlp->v().size() ? nlp->v() : v0;
  return out;
}

// ---------------------------------------------------------------------------
// Plain point evaluation: what every reported r is.
double r_at(const ResidualEvaluator& eval, const Eigen::VectorXd& z) {
  return lambda_max_sym(eval.detail(z.data()).S);
}

Eigen::VectorXd top_eigenvector(const ResidualEvaluator& eval, const Eigen::VectorXd& z) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(eval.detail(z.data()).S);
  return es.eigenvectors().col(es.eigenvalues().size() - 1);
}

// The exact maximum over the udot box at fixed (x, u): a vertex (lambda_max(S) is
// convex in udot). Keeps z itself when no vertex is better.
void polish_udot(const ResidualEvaluator& eval, const Box& box, int n, int m, Eigen::VectorXd& z, double& r) {
  r = r_at(eval, z);
  if (m == 0 || m > 12) return;
  Eigen::VectorXd best = z;
  for (unsigned mask = 0; mask < (1u << m); ++mask) {
    Eigen::VectorXd zz = z;
    for (int j = 0; j < m; ++j) zz[n + m + j] = (mask >> j) & 1u ? box.hi[n + m + j] : box.lo[n + m + j];
    const double rr = r_at(eval, zz);
    if (rr > r) r = rr, best = zz;
  }
  z = best;
}

// ---------------------------------------------------------------------------
// NLopt on r(z) directly, over the coordinates of positive width.
struct NloptData {
  const ResidualEvaluator* eval;
  Eigen::VectorXd base;
  std::vector<int> free;
  long evals = 0;
};

double nlopt_objective(unsigned nvar, const double* x, double*, void* data) {
  auto* d = static_cast<NloptData*>(data);
  Eigen::VectorXd z = d->base;
  for (unsigned i = 0; i < nvar; ++i) z[d->free[i]] = x[i];
  ++d->evals;
  const double r = r_at(*d->eval, z);
  return std::isfinite(r) ? r : -1e300;
}

// One global NLopt run (`direct` or `mlsl`), from the box's centre.
StartResult run_nlopt(const ResidualEvaluator& eval, const Box& box, const SearchConfig& cfg, bool direct,
                      double time_left) {
  NloptData data{&eval, box.center(), {}, 0};
  for (int k = 0; k < box.size(); ++k)
    if (box.hi[k] > box.lo[k]) data.free.push_back(k);
  StartResult s;
  s.origin = direct ? "nlopt-direct" : "nlopt-mlsl";
  const auto t0 = Clock::now();
  Eigen::VectorXd z = data.base;
  if (!data.free.empty()) {
    const auto nf = static_cast<unsigned>(data.free.size());
    std::vector<double> lo(nf), hi(nf), x(nf);
    for (unsigned i = 0; i < nf; ++i) {
      lo[i] = box.lo[data.free[i]];
      hi[i] = box.hi[data.free[i]];
      x[i] = data.base[data.free[i]];
    }
    nlopt_srand(cfg.seed);
    nlopt_opt opt = nlopt_create(direct ? NLOPT_GN_DIRECT_L : NLOPT_G_MLSL_LDS, nf);
    nlopt_opt local = nullptr;
    if (!direct) {
      local = nlopt_create(NLOPT_LN_BOBYQA, nf);
      nlopt_set_xtol_rel(local, 1e-8);
      nlopt_set_maxeval(local, 2000);
      nlopt_set_local_optimizer(opt, local);
    }
    nlopt_set_lower_bounds(opt, lo.data());
    nlopt_set_upper_bounds(opt, hi.data());
    nlopt_set_max_objective(opt, nlopt_objective, &data);
    nlopt_set_maxeval(opt, static_cast<int>(cfg.nlopt_max_evals));
    if (time_left > 0) nlopt_set_maxtime(opt, time_left);
    double f = 0;
    const nlopt_result res = nlopt_optimize(opt, x.data(), &f);
    s.status = std::string("nlopt:") + nlopt_result_to_string(res);
    // NLopt may end a hair outside its bounds (MLSL's local steps do).
    for (unsigned i = 0; i < nf; ++i) z[data.free[i]] = std::min(hi[i], std::max(lo[i], x[i]));
    nlopt_destroy(opt);
    if (local) nlopt_destroy(local);
  } else {
    s.status = "nlopt:no free coordinates";
  }
  s.z0 = z;
  s.r0 = r_at(eval, z);
  s.f_evals = data.evals;
  s.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return s;
}

// ---------------------------------------------------------------------------
// Results cross process boundaries as JSON.
nlohmann::json vec_json(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }
Eigen::VectorXd json_vec(const nlohmann::json& j) {
  const auto v = j.get<std::vector<double>>();
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}
nlohmann::json start_json(const StartResult& s) {
  return {{"index", s.index}, {"origin", s.origin}, {"z0", vec_json(s.z0)}, {"r0", s.r0},
          {"z", vec_json(s.z)}, {"v", vec_json(s.v)}, {"r", s.r}, {"status", s.status},
          {"iterations", s.iterations}, {"f_evals", s.f_evals}, {"g_evals", s.g_evals}, {"wall_s", s.wall_s}};
}
StartResult json_start(const nlohmann::json& j) {
  StartResult s;
  s.index = j.at("index");
  s.origin = j.at("origin");
  s.z0 = json_vec(j.at("z0"));
  s.r0 = j.at("r0");
  s.z = json_vec(j.at("z"));
  s.v = json_vec(j.at("v"));
  s.r = j.at("r");
  s.status = j.at("status");
  s.iterations = j.at("iterations");
  s.f_evals = j.at("f_evals");
  s.g_evals = j.at("g_evals");
  s.wall_s = j.at("wall_s");
  return s;
}

// Runs job(i) for i < count in `workers` forked processes (i = w, w + workers, ...).
std::vector<StartResult> run_in_workers(int count, int workers, const std::function<StartResult(int)>& job) {
  std::vector<StartResult> out(static_cast<std::size_t>(count));
  if (workers <= 1 || count <= 1) {
    for (int i = 0; i < count; ++i) out[static_cast<std::size_t>(i)] = job(i);
    return out;
  }
  workers = std::min(workers, count);
  std::fflush(stdout);
  std::fflush(stderr);
  std::vector<int> fds;
  std::vector<pid_t> pids;
  for (int w = 0; w < workers; ++w) {
    int p[2];
    if (::pipe(p) != 0) throw InternalError("pipe() failed");
    const pid_t pid = ::fork();
    if (pid < 0) throw InternalError("fork() failed");
    if (pid == 0) {
      ::close(p[0]);
      nlohmann::json arr = nlohmann::json::array();
      int code = 0;
      try {
        for (int i = w; i < count; i += workers) arr.push_back(start_json(job(i)));
      } catch (const std::exception& e) {
        arr = nlohmann::json{{"error", e.what()}};
        code = 1;
      }
      const std::string text = arr.dump();
      std::size_t done = 0;
      while (done < text.size()) {
        const ssize_t k = ::write(p[1], text.data() + done, text.size() - done);
        if (k <= 0) break;
        done += static_cast<std::size_t>(k);
      }
      ::close(p[1]);
      ::_exit(code);
    }
    ::close(p[1]);
    fds.push_back(p[0]);
    pids.push_back(pid);
  }
  std::string error;
  for (int w = 0; w < workers; ++w) {
    std::string text;
    char buf[65536];
    for (;;) {
      const ssize_t k = ::read(fds[static_cast<std::size_t>(w)], buf, sizeof buf);
      if (k <= 0) break;
      text.append(buf, static_cast<std::size_t>(k));
    }
    ::close(fds[static_cast<std::size_t>(w)]);
    int status = 0;
    ::waitpid(pids[static_cast<std::size_t>(w)], &status, 0);
    try {
      const nlohmann::json arr = nlohmann::json::parse(text);
      if (arr.is_object()) {
        error = arr.value("error", "worker failed");
        continue;
      }
      for (const auto& j : arr) {
        StartResult s = json_start(j);
        out[static_cast<std::size_t>(s.index)] = std::move(s);
      }
    } catch (const nlohmann::json::exception&) {
      error = "a search worker died (status " + std::to_string(status) + ")";
    }
  }
  if (!error.empty()) throw InternalError(error);
  return out;
}

double normalized_distance(const Box& box, const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  double d = 0;
  for (Eigen::Index k = 0; k < a.size(); ++k) {
    const double w = box.hi[k] - box.lo[k];
    if (w > 0) d = std::max(d, std::fabs(a[k] - b[k]) / w);
  }
  return d;
}

// Which bounds of the box the best point lies on (on_boundary: an x or u one).
void mark_active_bounds(const Model& model, SearchResult& res) {
  const int n = model.n, m = model.m, d = model.point_dim();
  (void)m;
  res.active_bounds.clear();
  res.on_boundary = false;
  const char* part[3] = {"x", "u", "udot"};
  for (int k = 0; k < d; ++k) {
    const int which = k < n ? 0 : (k < n + m ? 1 : 2);
    const int idx = which == 0 ? k + 1 : (which == 1 ? k - n + 1 : k - n - m + 1);
    const double w = res.box.hi[k] - res.box.lo[k];
    const double tol = 1e-7 * std::max(w, 1e-300);
    std::string side;
    if (w > 0 && res.argmax[k] <= res.box.lo[k] + tol) side = "lo";
    if (w > 0 && res.argmax[k] >= res.box.hi[k] - tol) side = "hi";
    if (side.empty()) continue;
    res.active_bounds.push_back(std::string(part[which]) + std::to_string(idx) + " = " + side);
    if (which < 2) res.on_boundary = true;
  }
}

}  // namespace

// ---------------------------------------------------------------------------
SearchResult worst_case_search(const Model& model, const SearchConfig& cfg) {
  const auto t_start = Clock::now();
  const int n = model.n, m = model.m, d = model.point_dim();
  const bool ipopt_starts = cfg.method == SearchConfig::Method::kIpopt || cfg.method == SearchConfig::Method::kPortfolio;
  const EvalOptions opts{cfg.drop_dMdu_udot, {}};
  const ResidualEvaluator eval(model, opts);
  const ContractionObjective obj(model, opts);
  if (!(cfg.tolerance > 0)) throw InputError("--tol", "", "expected a tolerance > 0");
  if (cfg.max_iterations < 1) throw InputError("--max-iter", "", "expected at least 1 iteration");
  if (!(cfg.shell_delta >= 0 && cfg.shell_delta <= 1))
    throw InputError("--shell", "", "expected a shell thickness in [0, 1]");

  SearchResult res;
  res.config = cfg;
  res.box = model.domain.joint();
  const Eigen::VectorXd width = res.box.hi - res.box.lo;
  res.box.lo -= cfg.shell_delta * width;
  res.box.hi += cfg.shell_delta * width;
  const int threads = cfg.threads > 0 ? cfg.threads : omp_get_max_threads();
  res.workers = threads;
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t_start).count(); };

  // ---- the seed sample ------------------------------------------------------
  std::vector<StartResult> starts;
  Eigen::VectorXd seed_best;
  if (cfg.seed_points > 0) {
    const SobolPoints sobol(res.box, cfg.seed_points, true, cfg.seed);
    const std::size_t N = cfg.seed_points;
    std::vector<double> z(N * static_cast<std::size_t>(d));
    std::vector<PointSummary> s(N);
    const BatchedResidual br(model, opts, false);
    const std::size_t block = 256;
    const auto blocks = static_cast<long>((N + block - 1) / block);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
    for (long b = 0; b < blocks; ++b) {
      const std::size_t lo = static_cast<std::size_t>(b) * block, k = std::min(block, N - lo);
      sobol.fill(lo, k, &z[lo * static_cast<std::size_t>(d)]);
      br.evaluate(&z[lo * static_cast<std::size_t>(d)], k, &s[lo]);
    }
    std::vector<std::size_t> order(N);
    std::iota(order.begin(), order.end(), 0);
    auto key = [&](std::size_t i) { return std::isfinite(s[i].r) ? s[i].r : -1e300; };
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key(a) > key(b); });
    auto point = [&](std::size_t i) {
      return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(&z[i * static_cast<std::size_t>(d)], d));
    };
    seed_best = point(order[0]);
    res.seed_r_max = r_at(eval, seed_best);
    if (ipopt_starts) {
      for (std::size_t i : order) {
        if (static_cast<int>(starts.size()) >= cfg.top_starts) break;
        const Eigen::VectorXd p = point(i);
        bool apart = true;
        for (const StartResult& st : starts) apart = apart && normalized_distance(res.box, p, st.z0) >= 0.05;
        if (!apart) continue;
        StartResult st;
        st.origin = "sobol-top";
        st.z0 = p;
        starts.push_back(st);
      }
    }
  }
  if (ipopt_starts && cfg.random_starts > 0) {
    const UniformPoints rnd(res.box, static_cast<std::size_t>(cfg.random_starts), cfg.seed, 7);
    std::vector<double> z(static_cast<std::size_t>(cfg.random_starts * d));
    rnd.fill(0, static_cast<std::size_t>(cfg.random_starts), z.data());
    for (int i = 0; i < cfg.random_starts; ++i) {
      StartResult st;
      st.origin = "random";
      st.z0 = Eigen::Map<const Eigen::VectorXd>(&z[static_cast<std::size_t>(i * d)], d);
      starts.push_back(st);
    }
  }
  for (const Eigen::VectorXd& g : cfg.given_starts) {
    if (g.size() != d)
      throw InputError("--start", "", "expected a point of " + std::to_string(d) + " values (x, u, udot), found " +
                                          std::to_string(g.size()));
    if (!res.box.contains(g))
      throw InputError("--start", "", "the start point lies outside the searched box",
                       "give a point inside the domain (or the shell's outer box with --shell)");
    StartResult st;
    st.origin = "given";
    st.z0 = g;
    starts.push_back(st);
  }
  // The global runs go first, so that with several workers they run beside the
  // first local solves; each is a start of its own, polished by Ipopt like the rest.
  std::vector<StartResult> global;
  if (cfg.method == SearchConfig::Method::kMlsl || cfg.method == SearchConfig::Method::kPortfolio) {
    global.emplace_back();
    global.back().origin = "nlopt-mlsl";
  }
  if (cfg.method == SearchConfig::Method::kDirect || cfg.method == SearchConfig::Method::kPortfolio) {
    global.emplace_back();
    global.back().origin = "nlopt-direct";
  }
  starts.insert(starts.begin(), global.begin(), global.end());
  for (std::size_t i = 0; i < starts.size(); ++i) {
    starts[i].index = static_cast<int>(i);
    if (starts[i].origin.rfind("nlopt", 0) != 0) starts[i].r0 = r_at(eval, starts[i].z0);
  }
  // In the portfolio a global run may use at most half of the time limit, so that
  // the local solves keep theirs.
  const double global_share = cfg.method == SearchConfig::Method::kPortfolio ? 0.5 : 1.0;

  // ---- local solves, in worker processes -----------------------------------------
  const auto job = [&](int i) -> StartResult {
    StartResult st = starts[static_cast<std::size_t>(i)];
    if (st.origin.rfind("nlopt", 0) == 0) {
      const double left = cfg.time_limit > 0 ? std::max(1e-3, global_share * cfg.time_limit - elapsed()) : 0;
      const int index = st.index;
      st = run_nlopt(eval, res.box, cfg, st.origin == "nlopt-direct", left);
      st.index = index;
    }
    const double left = cfg.time_limit > 0 ? cfg.time_limit - elapsed() : 0;
    if (cfg.time_limit > 0 && left <= 0) {
      st.status = "not_run:time_limit";
      st.z = st.z0;
      polish_udot(eval, res.box, n, m, st.z, st.r);
      st.v = top_eigenvector(eval, st.z);
      return st;
    }
    const auto t0 = Clock::now();
    const LocalSolve ls = solve_ipopt(obj, res.box, st.z0, top_eigenvector(eval, st.z0), cfg, left);
    const double nlopt_wall = st.wall_s;
    const long nlopt_evals = st.f_evals;
    st.status = st.status.empty() ? ls.status : st.status + "; ipopt:" + ls.status;
    st.iterations = ls.iterations;
    st.f_evals = nlopt_evals + ls.f_evals;
    st.g_evals = ls.g_evals;
    st.z = ls.z.cwiseMax(res.box.lo).cwiseMin(res.box.hi);
    polish_udot(eval, res.box, n, m, st.z, st.r);
    // Ipopt is not monotone: never report less than the start itself.
    if (!(st.r >= st.r0)) {
      st.z = st.z0;
      polish_udot(eval, res.box, n, m, st.z, st.r);
    }
    st.v = top_eigenvector(eval, st.z);
    st.wall_s = nlopt_wall + std::chrono::duration<double>(Clock::now() - t0).count();
    return st;
  };
  res.starts = run_in_workers(static_cast<int>(starts.size()), threads, job);

  // ---- candidates, best, distinct maxima ----------------------------------------
  std::vector<LocalMaximum> cand;
  for (const StartResult& st : res.starts) cand.push_back({st.r, st.z, st.index});
  if (seed_best.size()) {
    Eigen::VectorXd z = seed_best;
    double r = 0;
    polish_udot(eval, res.box, n, m, z, r);
    cand.push_back({r, z, -1});
  }
  if (cand.empty()) throw InputError("search", "", "no starts: give --starts, --random-starts or --seed-points");
  std::stable_sort(cand.begin(), cand.end(), [](const LocalMaximum& a, const LocalMaximum& b) {
    return (std::isfinite(a.r) ? a.r : -1e300) > (std::isfinite(b.r) ? b.r : -1e300);
  });
  for (const LocalMaximum& c : cand) {
    // The seed sample's point is a candidate for the best, not a local maximum.
    if (c.start < 0 && !res.maxima.empty()) continue;
    bool dup = false;
    for (const LocalMaximum& k : res.maxima)
      dup = dup || (normalized_distance(res.box, c.z, k.z) < 1e-5 && std::fabs(c.r - k.r) <= 1e-9 * (1 + std::fabs(k.r)));
    if (!dup) res.maxima.push_back(c);
  }
  res.r_max = res.maxima.front().r;
  res.argmax = res.maxima.front().z;
  res.eigvec = top_eigenvector(eval, res.argmax);

  // ---- what each method found on its own ------------------------------------------
  auto method_of = [](const std::string& origin) {
    return origin == "nlopt-mlsl" ? "mlsl" : origin == "nlopt-direct" ? "direct" : "ipopt";
  };
  for (const char* name : {"ipopt", "mlsl", "direct"}) {
    MethodResult mr;
    mr.method = name;
    for (const StartResult& st : res.starts) {
      if (std::string(method_of(st.origin)) != name) continue;
      ++mr.starts;
      mr.wall_s += st.wall_s;
      mr.evals += st.f_evals + st.g_evals;
      if (mr.starts == 1 || (std::isfinite(st.r) && !(st.r <= mr.r_max))) mr.r_max = st.r, mr.argmax = st.z;
    }
    if (mr.starts > 0) res.methods.push_back(mr);
  }
  if (seed_best.size()) {
    MethodResult mr;
    mr.method = "sample";
    mr.starts = 0;
    mr.evals = static_cast<long>(cfg.seed_points);
    mr.argmax = seed_best;
    polish_udot(eval, res.box, n, m, mr.argmax, mr.r_max);
    res.methods.push_back(mr);
  }

  mark_active_bounds(model, res);
  res.wall_s = elapsed();
  return res;
}

bool adopt_best_point(const Model& model, SearchResult& res, const Eigen::VectorXd& z, const std::string& origin) {
  const ResidualEvaluator eval(model, EvalOptions{res.config.drop_dMdu_udot, {}});
  const double r = r_at(eval, z);
  if (!(r > res.r_max)) return false;
  res.r_max = r;
  res.argmax = z;
  res.eigvec = top_eigenvector(eval, z);
  res.best_origin = origin;
  mark_active_bounds(model, res);
  return true;
}

std::string ipopt_derivative_check(const Model& model, const Box& box, const Eigen::VectorXd& z0,
                                   const Eigen::VectorXd& v0, EvalOptions options) {
  const ContractionObjective obj(model, options);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = make_app(1e-10, 0, 0);
  char path[] = "/tmp/asnde-derivcheck-XXXXXX";
  const int fd = ::mkstemp(path);
  if (fd < 0) throw InternalError("mkstemp failed");
  ::close(fd);
  app->Options()->SetStringValue("derivative_test", "first-order");
  app->Options()->SetNumericValue("derivative_test_tol", 1e-5);
  app->Options()->SetNumericValue("derivative_test_perturbation", 1e-7);
  app->Options()->SetIntegerValue("max_iter", 0);
  app->Options()->SetStringValue("output_file", path);
  app->Options()->SetIntegerValue("file_print_level", 5);
  if (app->Initialize() != Ipopt::Solve_Succeeded) throw InternalError("Ipopt failed to initialize");
  Ipopt::SmartPtr<SearchNlp> nlp = new SearchNlp(obj, box, z0, v0);
  app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp)));
  app = nullptr;  // closes the journal
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  std::remove(path);
  return ss.str();
}

}  // namespace asnde
