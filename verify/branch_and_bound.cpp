#include "verify/branch_and_bound.hpp"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <queue>
#include <sstream>

#include "models/error.hpp"
#include "models/json_source.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/box_step.hpp"
#include "verify/exact_volume.hpp"
#include "verify/leaf_proof.hpp"
#include "verify/region.hpp"
#include "verify/shards.hpp"
#include "verify/long_affine.hpp"
#include "verify/residual_bounds.hpp"

namespace asnde {

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::kCertified: return "certified";
    case Verdict::kViolated: return "violated";
    case Verdict::kUndecided: return "undecided";
  }
  return "?";
}

std::optional<QueueOrder> parse_queue_order(const std::string& name) {
  if (name == "volume") return QueueOrder::kVolume;
  if (name == "worst") return QueueOrder::kWorst;
  if (name == "decide") return QueueOrder::kDecide;
  return std::nullopt;
}

const char* queue_order_name(QueueOrder o) {
  return o == QueueOrder::kVolume ? "volume" : o == QueueOrder::kWorst ? "worst" : "decide";
}

Region box_region(const Model& model) {
  Region r;
  r.domain = model.domain.joint();
  r.cells = {r.domain};
  return r;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Node {
  Eigen::VectorXd lo, hi;
  double priority;     // the parent's upper bound: the worst boxes first
  std::uint64_t id;    // creation order, to break ties deterministically
  double volume;
  BoxBounds parent;    // the parent's bounds (hold on this box too)
  double urgency = 0;  // kDecide: residual / closeness of the parent's bounds to a verdict
  std::shared_ptr<const CutSlices> cut;  // the parent's (or an ancestor's) cut, if any
  double residual = 0;  // kVolume: the volume its cut leaves undecided (all of it without a cut)
  // The box whose forms proved `parent` (its parent's), where they did:
  // resume and recheck prove the bounds again from the same forms.
  Eigen::VectorXd forms_lo, forms_hi;
};


// How far the bounds [r_lower, r_upper] (r_lower <= 0 < r_upper) are from a
// verdict, relative to their width: min(r_upper, -r_lower) / (r_upper - r_lower),
// in (0, 1/2]; infinite or unknown bounds count as far (1/2).
double closeness(const BoxBounds& b) {
  const double w = b.r_upper - b.r_lower;
  if (!std::isfinite(w) || !(w > 0)) return 0.5;
  return std::max(std::min(b.r_upper, -b.r_lower) / w, 1e-12);
}

// The queue order: `worst` takes the largest proven upper bound first (it drives
// r_upper_bound down fastest); `volume` the largest box first (it decides the most
// volume per box bounded). Ties by creation order.
struct NodeOrder {
  QueueOrder order = QueueOrder::kVolume;
  bool operator()(const Node& a, const Node& b) const {
    if (order == QueueOrder::kVolume && a.residual != b.residual) return a.residual < b.residual;
    if (order == QueueOrder::kDecide && a.urgency != b.urgency) return a.urgency < b.urgency;
    if (a.priority != b.priority) return a.priority < b.priority;
    return a.id > b.id;
  }
};

bool decided(const BoxBounds& b) { return b.r_upper <= 0 || b.r_lower > 0; }

// What a leaf records of its bounds. The bounds handed to it are already those
// its own box or its forms box proves (BoxStepper::step keeps the inherited
// tightening out of every record; a box left queued without a forms box still
// carries its parent's). The lower bound is a claim only where it is the
// verdict (violated); elsewhere it is left out, as it was when inherited lower
// bounds reached records (a certified udot piece of the trained Duffing box at
// 9000 boxes held one that nothing could prove again).
BoxBounds recorded_bounds(BoxBounds b, Verdict v) {
  if (v != Verdict::kViolated) b.r_lower = -std::numeric_limits<double>::infinity();
  return b;
}

// Serialization of the state between rounds. Doubles are written with 17
// significant digits (exact round trip); infinities as strings.
nlohmann::json num(double v) {
  if (std::isfinite(v)) return v;
  return v > 0 ? "inf" : (v < 0 ? "-inf" : "nan");
}
double num(const nlohmann::json& j) {
  if (j.is_number()) return j.get<double>();
  const std::string s = j.get<std::string>();
  return s == "inf" ? kInf : s == "-inf" ? -kInf : std::numeric_limits<double>::quiet_NaN();
}
nlohmann::json vec(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(num(x));
  return a;
}
Eigen::VectorXd vec(const nlohmann::json& j) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) v[static_cast<Eigen::Index>(i)] = num(j.at(i));
  return v;
}
nlohmann::json bounds_json(const BoxBounds& b) {
  return nlohmann::json::array({num(b.r_lower), num(b.r_upper), num(b.metric_eig_min_lower),
                                num(b.metric_eig_max_upper), num(b.b_u_upper), num(b.b_w_upper)});
}
BoxBounds bounds_from(const nlohmann::json& j) {
  BoxBounds b;
  b.r_lower = num(j.at(0));
  b.r_upper = num(j.at(1));
  b.metric_eig_min_lower = num(j.at(2));
  b.metric_eig_max_upper = num(j.at(3));
  b.b_u_upper = num(j.at(4));
  b.b_w_upper = num(j.at(5));
  return b;
}

nlohmann::json cut_json(const std::shared_ptr<const CutSlices>& cuts) {
  if (!cuts) return nullptr;
  nlohmann::json a = nlohmann::json::array();
  for (const FormsCut& c : *cuts)
    a.push_back({vec(c.forms_lo), vec(c.forms_hi), c.h, num(c.certified_below), num(c.violated_above)});
  return a;
}
std::shared_ptr<const CutSlices> cut_from(const nlohmann::json& j) {
  if (j.is_null()) return nullptr;
  CutSlices cuts;
  for (const auto& s : j) {
    FormsCut c;
    c.forms_lo = vec(s.at(0));
    c.forms_hi = vec(s.at(1));
    c.h = s.at(2).get<std::vector<double>>();
    c.certified_below = num(s.at(3));
    c.violated_above = num(s.at(4));
    cuts.push_back(std::move(c));
  }
  return std::make_shared<const CutSlices>(std::move(cuts));
}

// The queue, with its nodes readable in storage order (for the state file).
struct Queue : std::priority_queue<Node, std::vector<Node>, NodeOrder> {
  explicit Queue(NodeOrder o) : std::priority_queue<Node, std::vector<Node>, NodeOrder>(o) {}
  const std::vector<Node>& nodes() const { return c; }
  const NodeOrder& order() const { return comp; }
};

// The loop's state.
struct State {
  explicit State(QueueOrder order) : queue(NodeOrder{order}) {}
  Queue queue;
  std::uint64_t next_id = 0;
  VerifyResult res;
  double certified = 0, violated = 0;  // running volume sums, for progress
  // The cut parts of the queued boxes and undecided leaves (running, for progress:
  // what a run stopped now would count).
  double cut_certified = 0, cut_violated = 0;
  // Adds (sign 1) or removes (-1) a box's cut parts; returns the volume its cut
  // leaves undecided (all of it without a cut).
  double add_cut(const std::shared_ptr<const CutSlices>& cut, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                 double volume, double sign) {
    if (!cut) return volume;
    double c = 0, v = 0;
    cut_shares(*cut, lo, hi, c, v);  // v <= 1 - c
    cut_certified += sign * volume * c;
    cut_violated += sign * volume * v;
    return volume * std::max(0.0, 1 - c - v);
  }
};

}  // namespace

nlohmann::json result_settings(const VerifyConfig& c) {
  return {{"min_width", c.min_width},
          {"batch", c.batch},
          {"drop_dMdu_udot", c.drop_dMdu_udot},
          {"bounder", bounder_name(c.bounder)},
          {"order", queue_order_name(c.order)},
          {"look_ahead", c.look_ahead},
          {"udot_pieces", c.udot_pieces},
          {"parent_forms", c.parent_forms},
          {"cuts", c.cuts},
          {"cut_slices", c.cut_slices},
          {"refine_constants", c.refine_boxes},
          {"fresh_symbols", fresh_symbols_name(c.affine.fresh_symbols)},
          {"fresh_symbol_budget", c.affine.fresh_symbol_budget},
          {"carry_fresh_symbols", c.affine.carry_fresh_symbols},
          {"second_order", c.affine.second_order},
          {"third_order_inputs", c.affine.third_order_inputs},
          {"eigen_frame", c.affine.eigen_frame}};
}

namespace {

nlohmann::json state_settings(const VerifyConfig& c) { return result_settings(c); }

// Takes the state's settings into `c`:
// for each one the resuming command line gave (c.explicit_settings) with another
// value, an InputError naming it. Keys an older state lacks keep c's values.
void adopt_settings(const nlohmann::json& st, VerifyConfig& c, const std::string& path) {
  const nlohmann::json now = state_settings(c);
  for (auto it = st.begin(); it != st.end(); ++it) {
    if (!now.contains(it.key())) continue;
    const bool given = std::find(c.explicit_settings.begin(), c.explicit_settings.end(), it.key()) !=
                       c.explicit_settings.end();
    if (given && now[it.key()] != it.value())
      throw InputError(path, "/settings/" + it.key(),
                       "the run was started with " + it.key() + " = " + it.value().dump() +
                           " and this command line asks for " + now[it.key()].dump() +
                           "; a resumed run keeps the settings that shape its result",
                       "resume without that option (the state's setting is kept), or start a new run without --resume");
  }
  // The key read last, so that a value of the wrong type is reported by its path.
  std::string reading;
  const auto get = [&](const char* key) -> const nlohmann::json* {
    reading = key;
    return st.contains(key) ? &st[key] : nullptr;
  };
  try {
    if (auto v = get("min_width")) c.min_width = v->get<double>();
    if (auto v = get("batch")) c.batch = v->get<std::size_t>();
    if (auto v = get("drop_dMdu_udot")) c.drop_dMdu_udot = v->get<bool>();
    if (auto v = get("bounder")) {
      const auto b = parse_bounder(v->get<std::string>());
      if (!b) throw InputError(path, "/settings/bounder", "expected affine, best or interval", "give the file --state-file wrote");
      c.bounder = *b;
    }
    if (auto v = get("look_ahead")) c.look_ahead = v->get<bool>();
    if (auto v = get("udot_pieces")) c.udot_pieces = v->get<bool>();
    if (auto v = get("parent_forms")) c.parent_forms = v->get<bool>();
    if (auto v = get("cuts")) c.cuts = v->get<bool>();
    if (auto v = get("cut_slices")) c.cut_slices = v->get<int>();
    if (auto v = get("refine_constants")) c.refine_boxes = v->get<std::size_t>();
    if (auto v = get("fresh_symbols")) {
      const std::string f = v->get<std::string>();
      if (f != "all" && f != "values" && f != "none")
        throw InputError(path, "/settings/fresh_symbols", "expected all, values or none", "give the file --state-file wrote");
      c.affine.fresh_symbols = f == "all" ? FreshSymbols::kAll : f == "values" ? FreshSymbols::kValues : FreshSymbols::kNone;
    }
    if (auto v = get("fresh_symbol_budget")) c.affine.fresh_symbol_budget = v->get<int>();
    if (auto v = get("carry_fresh_symbols")) c.affine.carry_fresh_symbols = v->get<bool>();
    if (auto v = get("second_order")) c.affine.second_order = v->get<bool>();
    // A state from before the cubic symbols: its forms had none.
    c.affine.third_order_inputs = 0;
    if (auto v = get("third_order_inputs")) c.affine.third_order_inputs = v->get<int>();
    // A state from before the frame was a setting: its forms were the coordinates'.
    c.affine.eigen_frame = false;
    if (auto v = get("eigen_frame")) c.affine.eigen_frame = v->get<bool>();
  } catch (const nlohmann::json::type_error& e) {
    throw InputError(path, "/settings/" + reading, std::string("a setting of the wrong type (") + e.what() + ")",
                     "give the file --state-file wrote");
  }
  if (const std::string bad = c.affine.invalid(); !bad.empty())
    throw InputError(path, "/settings", bad, "give the file --state-file wrote");
  if (!(c.min_width > 0) || c.batch < 1 || c.cut_slices < 0 || c.cut_slices > 64)
    throw InputError(path, "/settings", "a setting out of range (min_width > 0, batch >= 1, cut_slices 0..64)",
                     "give the file --state-file wrote");
}

}  // namespace

void apply_result_settings(const nlohmann::json& settings, VerifyConfig& config, const std::string& where) {
  VerifyConfig c = config;
  c.explicit_settings.clear();
  adopt_settings(settings, c, where);
  c.explicit_settings = config.explicit_settings;
  config = c;
}

namespace {

void write_state(const State& s, const Model& model, const std::string& path) {
  nlohmann::json j;
  j["format"] = "asnde-verify-state/1";
  j["checkpoint_sha256"] = model.sha256;
  const VerifyConfig& c = s.res.config;
  j["settings"] = state_settings(c);
  const Region& r = s.res.region;
  nlohmann::json cells = nlohmann::json::array();
  for (const Box& b : r.cells) cells.push_back({vec(b.lo), vec(b.hi)});
  j["region"] = {{"kind", r.kind}, {"cells", cells}, {"domain", {vec(r.domain.lo), vec(r.domain.hi)}},
                 {"volume_fraction_of_domain", r.volume_fraction_of_domain}, {"data_file", r.data_file},
                 {"data_sha256", r.data_sha256},
                 {"cells_per_axis", r.cells_per_axis}, {"dilate", r.dilate}};
  if (r.shard_count > 0) j["region"]["shard"] = {{"index", r.shard_index}, {"count", r.shard_count}, {"units", r.shard_units}};
  j["next_id"] = s.next_id;
  j["boxes"] = s.res.boxes;
  j["decided_by"] = {s.res.decided_by_affine, s.res.decided_by_interval};
  j["sub_boxes"] = s.res.sub_boxes;
  j["counterexample"] = s.res.have_counterexample
                            ? nlohmann::json{{"z", vec(s.res.counterexample)}, {"r", num(s.res.counterexample_r_lower)}}
                            : nlohmann::json(nullptr);
  // The leaves and the queue are written one at a time into the document's dump
  // at their markers (a state of millions of boxes as one JSON tree would take
  // several KB of memory per box); the queue in its pop order, from a sorted
  // index rather than a drained copy.
  j["leaves"] = "@@leaves@@";
  j["queue"] = "@@queue@@";
  const std::string text = j.dump();
  const std::size_t at_leaves = text.find("\"@@leaves@@\""), at_queue = text.find("\"@@queue@@\"");
  if (at_leaves == std::string::npos || at_queue == std::string::npos || at_queue < at_leaves)
    throw InternalError("write_state: the markers are missing");
  const std::vector<Node>& nodes = s.queue.nodes();
  std::vector<std::size_t> order(nodes.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  const NodeOrder less = s.queue.order();
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return less(nodes[b], nodes[a]); });
  // A temporary name of this process's own beside the file (two runs never
  // share one), removed when the write fails.
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp);
    out << text.substr(0, at_leaves) << '[';
    for (std::size_t i = 0; i < s.res.leaves.size(); ++i) {
      const LeafBox& l = s.res.leaves[i];
      if (i > 0) out << ',';
      out << nlohmann::json{vec(l.lo), vec(l.hi), static_cast<int>(l.verdict), bounds_json(l.bounds), num(l.volume),
                            l.forms_lo.size() > 0 ? nlohmann::json::array({vec(l.forms_lo), vec(l.forms_hi)})
                                                  : nlohmann::json(),
                            cut_json(l.cut)}
                 .dump();
    }
    out << ']' << text.substr(at_leaves + 12, at_queue - at_leaves - 12) << '[';
    for (std::size_t k = 0; k < order.size(); ++k) {
      const Node& n = nodes[order[k]];
      if (k > 0) out << ',';
      out << nlohmann::json{vec(n.lo), vec(n.hi), num(n.priority), n.id, num(n.volume), bounds_json(n.parent),
                            num(n.urgency), cut_json(n.cut),
                            n.forms_lo.size() > 0 ? nlohmann::json::array({vec(n.forms_lo), vec(n.forms_hi)})
                                                  : nlohmann::json()}
                 .dump();
    }
    out << ']' << text.substr(at_queue + 11) << "\n";
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw InputError(path, "", "cannot write the verifier's state file", "check the directory exists, is writable and the disk is not full");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw InputError(path, "", "cannot replace the verifier's state file", "check the directory is writable");
  }
}

State read_state(const Model& model, const std::string& path, const VerifyConfig& cfg) {
  // The whole file must be one JSON document (no NUL bytes, nothing after it).
  // Not const: operator[] on a const json with a missing key is undefined
  // behaviour (a use after free under ASan, found by tests/fuzz/fuzz_state); on
  // a mutable one it inserts null, which the typed reads below refuse.
  // The leaves and the queue are read as the file streams in (a state of
  // millions of boxes as one JSON tree would take several KB per box); the first
  // element that does not read is reported after the format and SHA-256 checks.
  std::vector<LeafBox> leaves;
  std::vector<Node> nodes;
  std::string bad;
  nlohmann::json j = parse_json_file_streaming(
      path, {"leaves", "queue"}, [&](const std::string& key, nlohmann::json& e, std::size_t i) {
        if (!bad.empty()) return;
        try {
          if (key == "leaves") {
            LeafBox l{vec(e.at(0)), vec(e.at(1)), static_cast<Verdict>(e.at(2).get<int>()), bounds_from(e.at(3)),
                      num(e.at(4)), {}, {}, nullptr, 0, 0};
            if (e.size() > 5 && !e.at(5).is_null()) l.forms_lo = vec(e.at(5).at(0)), l.forms_hi = vec(e.at(5).at(1));
            if (e.size() > 6) l.cut = cut_from(e.at(6));
            leaves.push_back(std::move(l));
          } else {
            nodes.push_back(Node{vec(e.at(0)), vec(e.at(1)), num(e.at(2)), e.at(3).get<std::uint64_t>(), num(e.at(4)),
                                 bounds_from(e.at(5)), num(e.at(6)), e.size() > 7 ? cut_from(e.at(7)) : nullptr, 0, {},
                                 {}});
            if (e.size() > 8 && !e.at(8).is_null())
              nodes.back().forms_lo = vec(e.at(8).at(0)), nodes.back().forms_hi = vec(e.at(8).at(1));
          }
        } catch (const nlohmann::json::exception& ex) {
          bad = "/" + key + "/" + std::to_string(i) + ": " + ex.what();
        }
      });
  if (!j.is_object()) throw InputError(path, "", "not a verifier state file", "give the file --state-file wrote");
  auto str = [&](const nlohmann::json& o, const char* key) {
    return o.is_object() && o.contains(key) && o[key].is_string() ? o[key].get<std::string>() : std::string();
  };
  if (str(j, "format") != "asnde-verify-state/1")
    throw InputError(path, "/format", "expected \"asnde-verify-state/1\"", "give the file --state-file wrote");
  if (str(j, "checkpoint_sha256") != model.sha256)
    throw InputError(path, "/checkpoint_sha256", "the state was written for another checkpoint",
                     "resume with the checkpoint the run started with");
  const auto order = j.contains("settings") && j.at("settings").is_object()
                         ? parse_queue_order(str(j.at("settings"), "order"))
                         : std::nullopt;
  if (!order)
    throw InputError(path, "/settings/order", "expected volume, decide or worst", "give the file --state-file wrote");
  State s(*order);
  try {
    VerifyConfig& c = s.res.config;
    c = cfg;
    c.order = *order;
    if (cfg.order != *order &&
        std::find(cfg.explicit_settings.begin(), cfg.explicit_settings.end(), "order") != cfg.explicit_settings.end())
      throw InputError(path, "/settings/order", std::string("the run was started with order = ") + queue_order_name(*order) +
                           " and this command line asks for " + queue_order_name(cfg.order),
                       "resume without --order, or start a new run without --resume");
    adopt_settings(j.at("settings"), c, path);
    const nlohmann::json& r = j.at("region");
    Region& reg = s.res.region;
    reg.kind = r.at("kind").get<std::string>();
    for (const auto& b : r.at("cells")) reg.cells.push_back({vec(b.at(0)), vec(b.at(1))});
    reg.domain = {vec(r.at("domain").at(0)), vec(r.at("domain").at(1))};
    reg.volume_fraction_of_domain = r.at("volume_fraction_of_domain").get<double>();
    reg.data_file = r.at("data_file").get<std::string>();
    reg.data_sha256 = r.value("data_sha256", std::string());
    reg.cells_per_axis = r.at("cells_per_axis").get<int>();
    reg.dilate = r.at("dilate").get<int>();
    if (r.contains("shard")) {
      reg.shard_index = r.at("shard").at("index").get<int>();
      reg.shard_count = r.at("shard").at("count").get<int>();
      reg.shard_units = r.at("shard").at("units").get<std::size_t>();
    }
    s.next_id = j.at("next_id").get<std::uint64_t>();
    s.res.boxes = j.at("boxes").get<std::size_t>();
    s.res.decided_by_affine = j.at("decided_by").at(0).get<std::size_t>();
    s.res.decided_by_interval = j.at("decided_by").at(1).get<std::size_t>();
    s.res.sub_boxes = j.value("sub_boxes", std::size_t{0});
    if (!j.at("counterexample").is_null()) {
      s.res.have_counterexample = true;
      s.res.counterexample = vec(j.at("counterexample").at("z"));
      s.res.counterexample_r_lower = num(j.at("counterexample").at("r"));
    }
    if (!j.at("leaves").is_array() || !j.at("queue").is_array())
      throw InputError(path, "", "damaged verifier state file: leaves and queue must be arrays",
                       "start the run again without --resume");
    if (!bad.empty())
      throw InputError(path, "", "damaged verifier state file: " + bad, "start the run again without --resume");
    s.res.leaves = std::move(leaves);
    for (const LeafBox& leaf : s.res.leaves) {
      if (leaf.verdict == Verdict::kCertified) s.certified += leaf.volume;
      if (leaf.verdict == Verdict::kViolated) s.violated += leaf.volume;
    }
    for (Node& q : nodes) {
      q.residual = s.add_cut(q.cut, q.lo, q.hi, q.volume, 1);
      s.queue.push(std::move(q));
    }
    nodes = {};
    for (const LeafBox& l : s.res.leaves)
      if (l.verdict == Verdict::kUndecided) s.add_cut(l.cut, l.lo, l.hi, l.volume, 1);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, "", std::string("damaged verifier state file: ") + e.what(),
                     "start the run again without --resume");
  }
  s.res.resumed = true;
  return s;
}

double box_volume(const Box& b) {
  double v = 1;
  for (Eigen::Index k = 0; k < b.size(); ++k) v *= b.hi[k] - b.lo[k];
  return v;
}

void accumulate(BoxBounds& into, const BoxBounds& b) {
  into.r_upper = std::max(into.r_upper, b.r_upper);
  into.r_lower = std::min(into.r_lower, b.r_lower);
  into.metric_eig_min_lower = std::min(into.metric_eig_min_lower, b.metric_eig_min_lower);
  into.metric_eig_max_upper = std::max(into.metric_eig_max_upper, b.metric_eig_max_upper);
  into.b_u_upper = std::max(into.b_u_upper, b.b_u_upper);
  into.b_w_upper = std::max(into.b_w_upper, b.b_w_upper);
}

BoxBounds empty_accumulator() {
  BoxBounds b;
  b.r_upper = -kInf;
  b.r_lower = kInf;
  b.metric_eig_min_lower = kInf;
  b.metric_eig_max_upper = -kInf;
  b.b_u_upper = -kInf;
  b.b_w_upper = -kInf;
  return b;
}

// How close a certified leaf is to setting one of the worst constants over the
// certified set (1: it sets it).
double constant_badness(const BoxBounds& l, const BoxBounds& worst) {
  auto ratio = [](double a, double b) { return b > 0 && std::isfinite(a) && std::isfinite(b) ? a / b : 1.0; };
  double bad = ratio(worst.metric_eig_min_lower, l.metric_eig_min_lower);
  bad = std::max(bad, ratio(l.metric_eig_max_upper, worst.metric_eig_max_upper));
  if (worst.b_u_upper > 0) bad = std::max(bad, ratio(l.b_u_upper, worst.b_u_upper));
  if (worst.b_w_upper > 0) bad = std::max(bad, ratio(l.b_w_upper, worst.b_w_upper));
  return bad;
}

// The refinement of the proven constants (VerifyConfig::refine_boxes): rounds of
// up to `batch` certified leaves, the worst first; each is halved along its
// widest (x, u) axis relative to the domain (M, B and E do not depend on udot)
// and replaced by its halves when both are certified by their own bounds (so
// that recheck confirms them). Stops early when out_of_time() says so. Returns
// the boxes bounded.
std::size_t refine_certified(const Model& model, std::vector<LeafBox>& leaves, const VerifyConfig& c,
                             const Box& domain, int threads, const std::function<bool()>& out_of_time) {
  const EvalOptions opts = c.eval_options();
  const Eigen::Index nu = model.n + model.m;
  std::vector<char> fixed(leaves.size(), 0);  // leaves that cannot be refined further
  std::size_t spent = 0;
  while (spent + 2 <= c.refine_boxes && !out_of_time()) {
    BoxBounds worst = empty_accumulator();
    std::vector<std::pair<double, std::size_t>> order;
    for (const LeafBox& l : leaves)
      if (l.verdict == Verdict::kCertified) accumulate(worst, l.bounds);
    for (std::size_t i = 0; i < leaves.size(); ++i)
      if (leaves[i].verdict == Verdict::kCertified && !fixed[i])
        order.emplace_back(constant_badness(leaves[i].bounds, worst), i);
    if (order.empty()) break;
    const std::size_t count = std::min({order.size(), c.batch, (c.refine_boxes - spent) / 2});
    std::partial_sort(order.begin(), order.begin() + static_cast<long>(count), order.end(),
                      [](const auto& a, const auto& b) { return a.first != b.first ? a.first > b.first : a.second < b.second; });
    std::vector<LeafBox> halves(2 * count);
    std::vector<char> ok(count, 0);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
    for (long q = 0; q < static_cast<long>(count); ++q) {
      const LeafBox& l = leaves[order[static_cast<std::size_t>(q)].second];
      int axis = -1;
      double top = 0;
      for (Eigen::Index k = 0; k < nu; ++k) {
        const double W = domain.hi[k] - domain.lo[k];
        const double w = W > 0 ? (l.hi[k] - l.lo[k]) / W : 0;
        if (w > c.min_width && w > top) top = w, axis = static_cast<int>(k);
      }
      if (axis < 0) continue;
      const double mid = 0.5 * (l.lo[axis] + l.hi[axis]);
      bool both = true;
      for (int side = 0; side < 2; ++side) {
        LeafBox& h = halves[2 * static_cast<std::size_t>(q) + static_cast<std::size_t>(side)];
        h = l;
        h.forms_lo.resize(0), h.forms_hi.resize(0);  // kept only where certified by its own bounds
        (side == 0 ? h.hi : h.lo)[axis] = mid;
        h.volume = 0.5 * l.volume;
        const BoxBounds own = bound_box(model, h.lo, h.hi, c.bounder, opts);
        both = both && own.r_upper <= 0;
        h.bounds = tightest(own, l.bounds);
      }
      ok[static_cast<std::size_t>(q)] = both;
    }
    spent += 2 * count;
    std::vector<LeafBox> next;
    std::vector<char> next_fixed;
    std::vector<long> slot(leaves.size(), -1);
    for (std::size_t q = 0; q < count; ++q) slot[order[q].second] = static_cast<long>(q);
    for (std::size_t i = 0; i < leaves.size(); ++i) {
      const long q = slot[i];
      if (q >= 0 && ok[static_cast<std::size_t>(q)]) {
        for (int side = 0; side < 2; ++side) {
          next.push_back(halves[2 * static_cast<std::size_t>(q) + static_cast<std::size_t>(side)]);
          next_fixed.push_back(0);
        }
        continue;
      }
      next.push_back(leaves[i]);
      next_fixed.push_back(fixed[i] || q >= 0);
    }
    leaves = std::move(next);
    fixed = std::move(next_fixed);
  }
  return spent;
}

// A run whose violated leaves were decided without a proven centre (a box that
// is violated from its first bound, say) still names a proven point: the centre
// of a violated leaf, the leaves with the largest lower bound first (up to 16
// point evaluations), with the point's own interval bound; where no centre's
// point bound is positive, the best leaf's centre with that leaf's lower bound,
// which holds at every point of it.
void add_counterexample(const Model& model, VerifyResult& res, const EvalOptions& opts) {
  std::vector<std::size_t> viol;
  for (std::size_t i = 0; i < res.leaves.size(); ++i)
    if (res.leaves[i].verdict == Verdict::kViolated) viol.push_back(i);
  if (viol.empty()) return;
  std::stable_sort(viol.begin(), viol.end(), [&](std::size_t a, std::size_t b) {
    return res.leaves[a].bounds.r_lower > res.leaves[b].bounds.r_lower;
  });
  for (std::size_t q = 0; q < viol.size() && q < 16; ++q) {
    const LeafBox& l = res.leaves[viol[q]];
    const Eigen::VectorXd c = 0.5 * (l.lo + l.hi);
    const ResidualEnclosure e = enclose_residual(model, c, c, opts);
    if (e.r_lower > 0 && (!res.have_counterexample || e.r_lower > res.counterexample_r_lower)) {
      res.have_counterexample = true;
      res.counterexample = c;
      res.counterexample_r_lower = e.r_lower;
    }
  }
  if (res.have_counterexample) return;
  const LeafBox& l = res.leaves[viol.front()];
  res.have_counterexample = true;
  res.counterexample = 0.5 * (l.lo + l.hi);
  res.counterexample_r_lower = l.bounds.r_lower;
}

VerifyResult run(const Model& model, State& s, const VerifyConfig& cfg) {
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  VerifyResult& res = s.res;
  const VerifyConfig& c = res.config;
  const EvalOptions opts = c.eval_options();
  res.threads = cfg.threads > 0 ? cfg.threads : omp_get_max_threads();
  res.stop_reason = "complete";
  double last_write = 0;
  const BoxStepper stepper(model, c, s.res.region.domain);
  if (cfg.runner) cfg.runner->begin(model, c, s.res.region.domain);
  res.ranks = cfg.runner ? cfg.runner->ranks() : 1;
  while (!s.queue.empty()) {
    if (res.boxes >= cfg.max_boxes) {
      res.stop_reason = "max_boxes";
      break;
    }
    if (cfg.time_limit > 0 && elapsed() > cfg.time_limit) {
      res.stop_reason = "time_limit";
      break;
    }
    if (cfg.stop_requested && cfg.stop_requested()) {
      res.stop_reason = "interrupted";
      break;
    }
    std::vector<Node> batch;
    // Whole rounds only (max_boxes is rounded up to one): a run stopped on
    // max_boxes and resumed goes through the same rounds as an uninterrupted one.
    while (!s.queue.empty() && batch.size() < c.batch) {
      batch.push_back(s.queue.top());
      s.queue.pop();
      s.add_cut(batch.back().cut, batch.back().lo, batch.back().hi, batch.back().volume, -1);
    }
    std::vector<BoxTask> tasks(batch.size());
    for (std::size_t i = 0; i < batch.size(); ++i) tasks[i] = {batch[i].lo, batch[i].hi, batch[i].parent};
    std::vector<BoxOutcome> out(batch.size());
    std::vector<char> skipped(batch.size(), 0);
    // Inside a long round, progress every 2 s; the time limit skips the boxes not
    // yet started (without a time limit every box of the round is bounded, so box
    // budgets give the same rounds).
    RoundHooks hooks;
    if (cfg.time_limit > 0) hooks.out_of_time = [&] { return elapsed() > cfg.time_limit; };
    double last_report = elapsed();
    const std::size_t before = res.boxes;
    if (cfg.progress)
      hooks.progress = [&](std::size_t done) {
        if (elapsed() - last_report < 2) return;
        last_report = elapsed();
        VerifyProgress p;
        p.boxes = before + done;
        p.queued = s.queue.size() + batch.size() - done;
        p.certified = s.certified + s.cut_certified;
        p.violated = s.violated + s.cut_violated;
        p.undecided = 1 - p.certified - p.violated;
        p.elapsed_s = last_report;
        cfg.progress(p);
      };
    if (cfg.runner) {
      cfg.runner->run_round(stepper, tasks, out, skipped, res.threads, hooks);
    } else {
      step_all(stepper, tasks.data(), tasks.size(), out.data(), skipped.data(), res.threads, hooks);
    }
    for (char k : skipped) res.boxes += k ? 0 : 1;
    for (const BoxOutcome& o : out) res.sub_boxes += o.sub_boxes;
    for (std::size_t i = 0; i < batch.size(); ++i) {
      const Node& b = batch[i];
      const BoxOutcome& o = out[i];
      if (skipped[i]) {  // back to the queue as it was
        s.add_cut(b.cut, b.lo, b.hi, b.volume, 1);
        s.queue.push(b);
        continue;
      }
      if (o.centre_violates && (!res.have_counterexample || o.centre_r_lower > res.counterexample_r_lower)) {
        res.have_counterexample = true;
        res.counterexample = o.centre;
        res.counterexample_r_lower = o.centre_r_lower;
      }
      Verdict v = Verdict::kUndecided;
      if (o.b.r_upper <= 0)
        v = Verdict::kCertified;
      else if (o.b.r_lower > 0)
        v = Verdict::kViolated;
      if (v != Verdict::kUndecided) (o.decided_by == 2 ? res.decided_by_interval : res.decided_by_affine) += 1;
      const std::shared_ptr<const CutSlices> cut = o.cut ? o.cut : b.cut;
      auto add_leaf = [&](const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, Verdict verdict,
                          const BoxBounds& bounds, double vol, bool from_forms = false) {
        res.leaves.push_back({lo, hi, verdict, recorded_bounds(bounds, verdict), vol, {}, {}, nullptr, 0, 0});
        if (from_forms) res.leaves.back().forms_lo = b.lo, res.leaves.back().forms_hi = b.hi;
        if (verdict == Verdict::kUndecided) res.leaves.back().cut = cut, s.add_cut(cut, lo, hi, vol, 1);
        if (verdict == Verdict::kCertified) s.certified += vol;
        if (verdict == Verdict::kViolated) s.violated += vol;
      };
      const bool pieces = v == Verdict::kUndecided && !o.leaf_pieces.empty();
      if (pieces) {
        for (const BoxOutcome::Piece& p : o.leaf_pieces)
          add_leaf(p.lo, p.hi, p.verdict, p.bounds, p.volume_share * b.volume, p.from_forms);
        res.decided_by_affine += 1;
      } else if (v != Verdict::kUndecided || o.axis < 0) {
        add_leaf(b.lo, b.hi, v, o.b, b.volume);
        continue;
      }
      for (const BoxOutcome::Kid& k : o.kids) {
        const double vol = k.volume_share * b.volume;
        const std::shared_ptr<const CutSlices>& kc = k.cut ? k.cut : cut;
        const double rest = s.add_cut(kc, k.lo, k.hi, vol, 1);
        Node n{k.lo, k.hi, k.bounds.r_upper, s.next_id++, vol, k.bounds, rest / closeness(k.bounds), kc, rest, {}, {}};
        if (k.from_forms) n.forms_lo = b.lo, n.forms_hi = b.hi;
        s.queue.push(std::move(n));
      }
    }
    if (!c.state_file.empty() && c.checkpoint_every > 0 && elapsed() - last_write >= c.checkpoint_every) {
      write_state(s, model, c.state_file);
      last_write = elapsed();
    }
    if (cfg.progress) {
      VerifyProgress p;
      p.boxes = res.boxes;
      p.queued = s.queue.size();
      p.certified = s.certified + s.cut_certified;
      p.violated = s.violated + s.cut_violated;
      p.undecided = 1 - p.certified - p.violated;
      p.elapsed_s = elapsed();
      cfg.progress(p);
    }
  }
  if (!c.state_file.empty()) write_state(s, model, c.state_file);  // where it stopped: resumable
  // Whatever is left in the queue is undecided; its bounds are its parent's.
  // (Taken from the queue itself: the run is over, and a copy of the queue or
  // of the leaves would double the memory of a run with millions of them.)
  res.leaves.reserve(res.leaves.size() + s.queue.size());
  for (; !s.queue.empty(); s.queue.pop()) {
    const Node& b = s.queue.top();
    res.leaves.push_back({b.lo, b.hi, Verdict::kUndecided, recorded_bounds(b.parent, Verdict::kUndecided), b.volume,
                          b.forms_lo, b.forms_hi, b.cut, 0, 0});
  }
  if (c.refine_boxes > 0)
    res.boxes += refine_certified(model, res.leaves, c, s.res.region.domain, res.threads,
                                  [&] { return cfg.time_limit > 0 && elapsed() > cfg.time_limit; });
  res.certified_fraction = res.violated_fraction = res.undecided_fraction = 0;
  res.region_bounds = empty_accumulator();
  res.certified_bounds = empty_accumulator();
  res.cut_certified_fraction = res.cut_violated_fraction = 0;
  for (LeafBox& l : res.leaves) {
    // An undecided leaf's shares in its cut's parts count as certified and violated.
    l.cut_certified = l.cut_violated = 0;
    if (l.verdict == Verdict::kUndecided && l.cut) {
      cut_shares(*l.cut, l.lo, l.hi, l.cut_certified, l.cut_violated);
      l.cut_violated = std::min(l.cut_violated, 1 - l.cut_certified);
      res.cut_certified_fraction += l.volume * l.cut_certified;
      res.cut_violated_fraction += l.volume * l.cut_violated;
    }
    if (l.verdict == Verdict::kUndecided) {
      res.certified_fraction += l.volume * l.cut_certified;
      res.violated_fraction += l.volume * l.cut_violated;
      res.undecided_fraction += l.volume * (1 - l.cut_certified - l.cut_violated);
    } else {
      (l.verdict == Verdict::kCertified ? res.certified_fraction : res.violated_fraction) += l.volume;
    }
    accumulate(res.region_bounds, l.bounds);
    if (l.verdict == Verdict::kCertified || l.cut_certified > 0) accumulate(res.certified_bounds, l.bounds);
  }
  res.r_upper_bound = res.region_bounds.r_upper;
  if (!res.have_counterexample) add_counterexample(model, res, opts);
  res.wall_s = elapsed();
  return std::move(res);  // s.res: the state is done with
}

}  // namespace

BoxBounds bound_box(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, Bounder bounder,
                    EvalOptions options, int* decided_by, Eigen::VectorXd* split_score, UdotPieceRequest pieces,
                    std::optional<LongBoxForms>* forms) {
  int by = 0;
  BoxBounds b;
  const bool use_affine = bounder != Bounder::kInterval && affine_supported(model);
  if (pieces.out) pieces.out->clear();
  if (use_affine && options.bounder.carry_fresh_symbols) {
    std::optional<LongBoxForms> own;
    std::optional<LongBoxForms>& F = forms ? *forms : own;
    F.emplace(model, lo, hi, options);
    b = F->bounds(split_score, pieces);
    if (decided(b)) by = 1;
  } else if (use_affine) {
    const ResidualParts<Affine> p = affine_residual(model, lo, hi, options);
    b = affine_box_bounds_from(model, p);
    if (decided(b)) by = 1;
    if (split_score) {
      // width x sensitivity: |coefficient| of each symbol in S, plus the remainder
      // shared among the (x, u) coordinates by width in the networks' units (it
      // shrinks when they are split, not when udot is).
      const Eigen::Index d = lo.size();
      Eigen::VectorXd s = Eigen::VectorXd::Zero(d);
      double rem = 0;
      for (Eigen::Index i = 0; i < p.S.rows(); ++i)
        for (Eigen::Index j = i; j < p.S.cols(); ++j) {
          for (Eigen::Index k = 0; k < d; ++k) s[k] += std::fabs(p.S(i, j).a[k]);
          rem += p.S(i, j).e;
        }
      *split_score = finish_split_score(s, rem, lo, hi, model.n + model.m, nonlinear_axis_weights(model));
    }
  }
  if (!use_affine || (bounder == Bounder::kBest && by == 0)) {
    b = use_affine ? tightest(b, interval_box_bounds(model, lo, hi, options)) : interval_box_bounds(model, lo, hi, options);
    if (by == 0 && decided(b)) by = 2;
  }
  if (decided_by) *decided_by = by;
  return b;
}

VerifyResult verify(const Model& model, const Region& region, const VerifyConfig& cfg) {
  if (!(cfg.min_width > 0)) throw InputError("--min-width", "", "expected a width > 0");
  State s(cfg.order);
  s.res.config = cfg;
  s.res.region = region;
  double total = 0;
  for (const Box& b : region.cells) {
    if (b.size() != model.point_dim()) throw InternalError("verify: a region cell of the wrong dimension");
    total += box_volume(b);
  }
  for (const Box& b : region.cells)
  {
    const double v = total > 0 ? box_volume(b) / total : 1.0 / region.cells.size();
    s.queue.push(Node{b.lo, b.hi, kInf, s.next_id++, v, {}, v / 0.5, nullptr, v, {}, {}});
  }
  return run(model, s, cfg);
}

namespace {

// A state file is not trusted: before a run continues from it, its region must
// be the one its settings make (a tube rebuilt from its data), its leaves and
// queued boxes finite, inside the region, disjoint and covering it exactly
// (verify/exact_volume.hpp), their volume shares right, and every bound it
// carries proven again from the boxes' coordinates (verify/leaf_proof.hpp): each
// leaf's verdict and bounds, each queued box's inherited bounds, each cut, the
// counterexample. Anything else is refused with an InputError naming the place.
void validate_state(const Model& model, State& s, const std::string& path) {
  const std::string fix = "the state file was altered or damaged: start the run again without --resume";
  Region& reg = s.res.region;
  const int dim = model.point_dim();
  Region expect;
  const bool shard = reg.shard_count > 0;
  if (reg.kind == "box" && shard) {
    expect = box_region(model);
  } else if (reg.kind == "box") {
    // The domain box, or (verify_region) boxes of the caller's inside it: each
    // must lie in the domain and no two overlap.
    expect = box_region(model);
    const bool domain_box = reg.cells.size() == 1 && reg.cells[0].size() == dim &&
                            (reg.cells[0].lo.array() == expect.domain.lo.array()).all() &&
                            (reg.cells[0].hi.array() == expect.domain.hi.array()).all();
    if (!domain_box) {
      std::vector<BoxRef> cr;
      for (const Box& c : reg.cells) {
        if (c.size() != dim || !c.lo.allFinite() || !c.hi.allFinite() || (c.lo.array() > c.hi.array()).any() ||
            (c.lo.array() < expect.domain.lo.array()).any() || (c.hi.array() > expect.domain.hi.array()).any())
          throw InputError(path, "/region/cells", "a cell that is not a box inside the domain", fix);
        cr.push_back({&c.lo, &c.hi});
      }
      std::vector<int> ax;
      for (int k = 0; k < dim; ++k)
        if (expect.domain.hi[k] > expect.domain.lo[k]) ax.push_back(k);
      std::size_t overlaps = 0;
      overlapping_boxes(cr, ax, expect.domain.hi - expect.domain.lo, 0, &overlaps);
      if (reg.cells.empty() || overlaps) throw InputError(path, "/region/cells", "cells that overlap, or none", fix);
      expect.cells = reg.cells;
    }
  } else if (reg.kind == "tube") {
    if (!std::ifstream(reg.data_file, std::ios::binary))
      throw InputError(reg.data_file, "", "cannot read the tube's data, from which resume rebuilds the region (" + path +
                                              " /region/data_file)",
                       "resume from the directory the run started in, with its data file in place");
    expect = tube_region_from_csv(model, reg.data_file, reg.cells_per_axis, reg.dilate);
    if (!reg.data_sha256.empty() && expect.data_sha256 != reg.data_sha256)
      throw InputError(reg.data_file, "", "this data file is not the one the run's tube was built from (" + path +
                                              " /region/data_sha256 differs)",
                       "resume with the data file the run started with");
  } else {
    throw InputError(path, "/region/kind", "expected box or tube", fix);
  }
  if (shard) {
    // A shard's cells must be units of the region its settings make.
    const std::string data_sha = expect.data_sha256;
    expect = restrict_to_units(expect, model.n + model.m, reg.shard_index, reg.shard_count, reg.cells, path,
                               "/region/cells");
    expect.data_sha256 = data_sha;
  }
  if (reg.domain.size() != dim || !(expect.domain.lo.array() == reg.domain.lo.array()).all() ||
      !(expect.domain.hi.array() == reg.domain.hi.array()).all())
    throw InputError(path, "/region/domain",
                     std::string("the run's domain is not ") +
                         (model.domain_overridden ? "the box given with --domain here" : "the checkpoint's"),
                     "resume with the --domain the run was started with (or without one if it had none)");
  bool same = expect.cells.size() == reg.cells.size();
  for (std::size_t i = 0; same && i < reg.cells.size(); ++i)
    same = reg.cells[i].size() == dim && (reg.cells[i].lo.array() == expect.cells[i].lo.array()).all() &&
           (reg.cells[i].hi.array() == expect.cells[i].hi.array()).all();
  if (!same) throw InputError(path, "/region", "the region is not the one its settings and the checkpoint make", fix);
  expect.data_file = reg.data_file;
  expect.volume_fraction_of_domain = reg.volume_fraction_of_domain;
  reg = expect;

  // The boxes: leaves, then the queue in its order.
  std::vector<Node> queued;
  for (auto q = s.queue; !q.empty(); q.pop()) queued.push_back(q.top());
  const std::size_t L = s.res.leaves.size(), N = L + queued.size();
  std::vector<BoxRef> refs(N);
  auto where = [&](std::size_t i) {
    return i < L ? "/leaves/" + std::to_string(i) : "/queue (box " + std::to_string(i - L) + " in queue order)";
  };
  const Box& dom = reg.domain;
  std::vector<int> axes;
  for (int k = 0; k < dim; ++k)
    if (dom.hi[k] > dom.lo[k]) axes.push_back(k);
  const RegionIndex index(reg);
  double region_volume = 0;
  for (const Box& c : reg.cells) region_volume += [&] {
    double v = 1;
    for (int k : axes) v *= c.hi[k] - c.lo[k];
    return v;
  }();
  for (std::size_t i = 0; i < N; ++i) {
    const Eigen::VectorXd& lo = i < L ? s.res.leaves[i].lo : queued[i - L].lo;
    const Eigen::VectorXd& hi = i < L ? s.res.leaves[i].hi : queued[i - L].hi;
    const double volume = i < L ? s.res.leaves[i].volume : queued[i - L].volume;
    if (lo.size() != dim || hi.size() != dim || !lo.allFinite() || !hi.allFinite() || (lo.array() > hi.array()).any())
      throw InputError(path, where(i), "a box that is not " + std::to_string(dim) + " finite [lo, hi] pairs", fix);
    if (index.cell_holding(lo, hi) < 0) throw InputError(path, where(i), "a box outside the region", fix);
    double v = 1;
    for (int k : axes) v *= hi[k] - lo[k];
    v /= region_volume;
    if (!(std::fabs(volume - v) <= 1e-9 * v + 1e-300))
      throw InputError(path, where(i), "the box's volume share " + std::to_string(volume) + " is not its volume's", fix);
    refs[i] = {&lo, &hi};
  }
  std::size_t overlaps = 0;
  const auto pairs = overlapping_boxes(refs, axes, dom.hi - dom.lo, 1, &overlaps);
  if (overlaps)
    throw InputError(path, where(pairs.front().second), "boxes overlap (" + where(pairs.front().first) + " too)", fix);
  const VolumeTally t = tally_volumes([&] {
    std::vector<BoxRef> c;
    for (const Box& b : reg.cells) c.push_back({&b.lo, &b.hi});
    return c;
  }(), refs, std::vector<int>(N, 0), 1, axes);
  if (t.total_vs_reference != 0)
    throw InputError(path, "/queue", "the leaves and the queued boxes do not cover the region exactly (a box removed?)", fix);

  // Every bound again.
  const EvalOptions opts = s.res.config.eval_options();
  constexpr int kDepth = 6;
  std::vector<unsigned> unmet(N, 0);
  std::vector<char> cut_ok(N, 1);
#pragma omp parallel for schedule(dynamic, 16)
  for (long ii = 0; ii < static_cast<long>(N); ++ii) {
    const std::size_t i = static_cast<std::size_t>(ii);
    static const Eigen::VectorXd none;
    const bool leaf = i < L;
    const BoxBounds& b = leaf ? s.res.leaves[i].bounds : queued[i - L].parent;
    const std::shared_ptr<const CutSlices>& cut = leaf ? s.res.leaves[i].cut : queued[i - L].cut;
    BoundClaims claims = BoundClaims::of(b);
    if (leaf && s.res.leaves[i].verdict == Verdict::kCertified) claims.r_upper = std::min(claims.r_upper, 0.0);
    if (leaf && s.res.leaves[i].verdict == Verdict::kViolated && !(claims.r_lower > 0))
      claims.r_lower = 0, claims.r_lower_strict = true;
    unmet[i] = prove_claims(model, dom, *refs[i].lo, *refs[i].hi, leaf ? s.res.leaves[i].forms_lo : queued[i - L].forms_lo,
                            leaf ? s.res.leaves[i].forms_hi : queued[i - L].forms_hi, opts, claims, kDepth);
    if (cut && !(leaf && s.res.leaves[i].verdict != Verdict::kUndecided))
      cut_ok[i] = confirm_cut_slices(model, dom, *refs[i].lo, *refs[i].hi, *cut, opts);
  }
  for (std::size_t i = 0; i < N; ++i) {
    if (unmet[i])
      throw InputError(path, where(i), "its bounds (" + claim_names(unmet[i]) + (i < L ? ", and its verdict" : "") +
                                           ") are not proven again", fix);
    if (!cut_ok[i]) throw InputError(path, where(i), "its cut is not proven again", fix);
  }
  if (s.res.have_counterexample) {
    const Eigen::VectorXd& z = s.res.counterexample;
    bool ok = z.size() == dim && z.allFinite() && index.cell_holding(z, z) >= 0;
    if (ok) {
      const ResidualEnclosure e = enclose_residual(model, z, z, opts);
      ok = e.r_lower > 0 && e.r_lower >= s.res.counterexample_r_lower;
    }
    if (!ok) throw InputError(path, "/counterexample", "the counterexample is not proven again at its point", fix);
  }
  std::uint64_t top = 0;
  for (const Node& q : queued) top = std::max(top, q.id + 1);
  if (s.next_id < top) throw InputError(path, "/next_id", "below a queued box's id", fix);
  // The queue's order keys follow from the (now proven) bounds.
  Queue fresh(NodeOrder{s.res.config.order});
  for (Node& q : queued) {
    q.priority = q.parent.r_upper;
    q.urgency = q.residual / closeness(q.parent);
    fresh.push(std::move(q));
  }
  s.queue = std::move(fresh);
}

}  // namespace

VerifyResult resume_verify(const Model& model, const std::string& state_file, const VerifyConfig& cfg) {
  State s = read_state(model, state_file, cfg);
  validate_state(model, s, state_file);
  s.res.config.state_file = cfg.state_file.empty() ? state_file : cfg.state_file;
  return run(model, s, cfg);
}

VerifyResult verify_region(const Model& model, const Box& box, const VerifyConfig& config) {
  Region r = box_region(model);
  r.cells = {box};
  const double whole = box_volume(r.domain);
  r.volume_fraction_of_domain = whole > 0 ? box_volume(box) / whole : 1.0;
  return verify(model, r, config);
}

}  // namespace asnde
