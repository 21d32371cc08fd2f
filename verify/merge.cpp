#include "verify/merge.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "models/error.hpp"
#include "models/json_source.hpp"
#include "models/sha256.hpp"
#include "verify/region.hpp"
#include "verify/shards.hpp"

namespace asnde {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const char* const kFix = "merge the certificates of one `verify --shard I/N --boxes` run per shard, all made with the "
                         "same checkpoint, region and settings";

// The settings that may differ between shards: budgets and how each ran.
bool run_only_setting(const std::string& key) {
  return key == "max_boxes" || key == "time_limit_s" || key == "threads" || key == "ranks" || key == "resumed";
}

nlohmann::json result_shaping(const nlohmann::json& settings) {
  nlohmann::json out = nlohmann::json::object();
  for (auto it = settings.begin(); it != settings.end(); ++it)
    if (!run_only_setting(it.key())) out[it.key()] = it.value();
  return out;
}

// A bound that may be null (no bound): +-inf.
double bound_of(const JsonNode& doc, const std::string& key, double none) {
  const auto v = doc.find(key);
  return v ? v->number() : none;
}
nlohmann::json bound_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

std::string file_bytes(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Shard {
  std::string file;
  nlohmann::json doc;
  int index = 0, count = 0;
  double volume = 0;  // of the domain
};

}  // namespace

MergeResult merge_shards(const Model& checkpoint_model, const std::vector<std::string>& files,
                         const MergeOptions& options) {
  const Model& model = checkpoint_model;
  const auto t0 = std::chrono::steady_clock::now();
  if (files.empty()) throw InputError("merge", "", "no shard certificates given", kFix);
  std::vector<Shard> shards;
  for (const std::string& f : files) {
    Shard s;
    s.file = f;
    s.doc = parse_json_file(f);
    const JsonNode root(s.doc, "", f);
    root.expect_object();
    if (root.at("format").string() != "asnde-cert/1")
      root.at("format").fail("expected \"asnde-cert/1\"", "give certificates written by `asnde-audit verify --shard`");
    if (root.at("checkpoint").at("sha256").string() != model.sha256)
      root.at("checkpoint").at("sha256").fail("the certificate was made for another checkpoint",
                                              "merge with the checkpoint the shards were verified with");
    const JsonNode reg = root.at("region");
    const auto sh = reg.find("shard");
    if (!sh) reg.fail("not a shard's certificate (no region.shard)", "verify each part with --shard I/N");
    if (!root.has("boxes"))
      throw InputError(f, "/boxes", "the shard's certificate lists no boxes, which merge must prove again",
                       "verify the shard again with --boxes");
    root.at("boxes").expect_array(-1, "the leaf boxes");
    root.at("settings").expect_object();
    root.at("region").expect_object();
    root.at("region").at("kind").string();
    const long index = sh->at("index").integer(), count = sh->at("count").integer();
    if (count < 1 || count > 4096 || index < 0 || index >= count)
      sh->fail("expected a shard index and count with 0 <= index < count <= 4096", kFix);
    s.index = static_cast<int>(index);
    s.count = static_cast<int>(count);
    shards.push_back(std::move(s));
  }
  std::stable_sort(shards.begin(), shards.end(), [](const Shard& a, const Shard& b) { return a.index < b.index; });

  // One region, one shard count, the same settings.
  const Shard& first = shards.front();
  const int N = first.count;
  const nlohmann::json& reg0 = first.doc.at("region");
  const nlohmann::json shaping0 = result_shaping(first.doc.at("settings"));
  for (const Shard& s : shards) {
    const JsonNode root(s.doc, "", s.file);
    if (s.count != N)
      root.at("region").at("shard").at("count").fail("a shard count other than the first certificate's (" +
                                                         std::to_string(N) + ")", kFix);
    const nlohmann::json& reg = s.doc.at("region");
    for (const char* key : {"kind", "domain", "data_sha256", "cells_per_axis", "dilate"})
      if (reg.value(key, nlohmann::json()) != reg0.value(key, nlohmann::json()))
        root.at("region").fail(std::string("a region whose ") + key + " differs from " + first.file + "'s", kFix);
    if (!s.doc.contains("settings") || !s.doc.at("settings").is_object())
      root.at("settings").fail("expected the run's settings", kFix);
    const nlohmann::json shaping = result_shaping(s.doc.at("settings"));
    if (shaping != shaping0) {
      std::string which;
      for (auto it = shaping.begin(); it != shaping.end(); ++it)
        if (!shaping0.contains(it.key()) || shaping0.at(it.key()) != it.value()) which = it.key();
      for (auto it = shaping0.begin(); it != shaping0.end() && which.empty(); ++it)
        if (!shaping.contains(it.key())) which = it.key();
      root.at("settings").fail("the setting \"" + which + "\" differs from " + first.file + "'s", kFix);
    }
  }
  if (static_cast<int>(shards.size()) != N) {
    std::string missing;
    std::vector<char> have(static_cast<std::size_t>(N), 0);
    for (const Shard& s : shards) have[static_cast<std::size_t>(s.index)] = 1;
    for (int i = 0; i < N; ++i)
      if (!have[static_cast<std::size_t>(i)]) missing += (missing.empty() ? "" : ", ") + std::to_string(i);
    throw InputError(shards.size() < static_cast<std::size_t>(N) ? "merge" : shards.back().file, "",
                     std::to_string(shards.size()) + " certificates for " + std::to_string(N) + " shards" +
                         (missing.empty() ? " (an index given twice)" : " (missing: " + missing + ")"),
                     "give each shard's certificate once");
  }
  for (std::size_t i = 0; i < shards.size(); ++i)
    if (shards[i].index != static_cast<int>(i))
      throw InputError(shards[i].file, "/region/shard/index", "shard " + std::to_string(shards[i].index) + " given twice",
                       "give each shard's certificate once");

  // The whole region, rebuilt from the checkpoint (on the shards' --domain box,
  // if their run had one; they must agree) and a tube's data; the shards' cells
  // must be its units, each in exactly one shard.
  for (const Shard& s : shards)
    if (s.doc.value("domain_source", std::string("checkpoint")) != first.doc.value("domain_source", std::string("checkpoint")))
      JsonNode(s.doc, "", s.file).fail("a domain_source other than " + first.file + "'s", kFix);
  const Model on_box = model_for_certificate(checkpoint_model, first.doc, first.file);
  Region full = box_region(on_box);
  const std::string kind = reg0.value("kind", std::string());
  if (kind == "tube") {
    const JsonNode r(reg0, "/region", first.file);
    const std::string data = options.data_file.empty() ? r.at("data").string() : options.data_file;
    if (!std::ifstream(data, std::ios::binary))
      throw InputError(data, "", "cannot read the tube's data (" + first.file + " /region/data)",
                       "pass the data file the shards were verified on with --data");
    full = tube_region_from_csv(on_box, data, static_cast<int>(r.at("cells_per_axis").integer()),
                                static_cast<int>(r.at("dilate").integer()));
    if (r.at("data_sha256").string() != full.data_sha256)
      throw InputError(data, "", "this data file is not the one the shards' tube was built from (" + first.file +
                                     " /region/data_sha256 differs)",
                       "pass the data file the shards were verified on with --data");
  } else if (kind != "box") {
    JsonNode(reg0, "/region", first.file).at("kind").fail("expected box or tube", kFix);
  }
  const int dim = model.point_dim();
  const std::size_t units = shard_units(full, N, model.n + model.m).size();
  std::vector<int> owner(units, -1);
  for (Shard& s : shards) {
    const JsonNode cs = JsonNode(s.doc, "", s.file).at("region").at("shard").at("cells");
    const std::size_t q = cs.expect_array(-1, "the shard's cells");
    std::vector<Box> cells;
    for (std::size_t i = 0; i < q; ++i) cells.push_back({cs.at(i).at("lo").vector(dim), cs.at(i).at("hi").vector(dim)});
    std::vector<std::size_t> idx;
    const Region r = restrict_to_units(full, model.n + model.m, s.index, N, cells, s.file, "/region/shard/cells", &idx);
    for (std::size_t k = 0; k < idx.size(); ++k) {
      if (owner[idx[k]] >= 0)
        throw InputError(s.file, "/region/shard/cells/" + std::to_string(k),
                         "a cell that shard " + std::to_string(owner[idx[k]]) + " holds too", kFix);
      owner[idx[k]] = s.index;
    }
    s.volume = r.volume_fraction_of_domain;
  }
  for (std::size_t u = 0; u < units; ++u)
    if (owner[u] < 0)
      throw InputError("merge", "", "unit " + std::to_string(u) + " of the region is in no shard's certificate", kFix);

  // The joined document.
  double total = 0;
  for (const Shard& s : shards) total += s.volume;
  nlohmann::json out;
  for (const char* key : {"format", "tool", "evidence", "note", "checkpoint", "domain_source", "r_unit", "model"})
    if (first.doc.contains(key)) out[key] = first.doc.at(key);
  nlohmann::json region = reg0;
  region.erase("shard");
  region["cells"] = full.cells.size();
  region["volume_fraction_of_domain"] = full.volume_fraction_of_domain;
  out["region"] = region;
  nlohmann::json settings = first.doc.at("settings");
  long max_boxes = 0;
  double time_limit = 0;
  for (const Shard& s : shards) {
    const nlohmann::json& st = s.doc.at("settings");
    if (st.contains("max_boxes") && st.at("max_boxes").is_number_integer()) max_boxes += st.at("max_boxes").get<long>();
    if (st.contains("time_limit_s") && st.at("time_limit_s").is_number())
      time_limit = std::max(time_limit, st.at("time_limit_s").get<double>());
  }
  settings["max_boxes"] = max_boxes;
  settings["time_limit_s"] = time_limit;
  settings["shards"] = N;
  out["settings"] = settings;

  double cf = 0, vf = 0, uf = 0, ccf = 0, cvf = 0, r_upper = -kInf, eig_min = kInf, eig_max = -kInf, bu = -kInf,
         bw = -kInf, wall = 0;
  BoxBounds cset{-kInf, -kInf, kInf, -kInf, -kInf, -kInf};
  bool any_cset = false, complete = true;
  std::string stop = "complete";
  long bounded = 0, from_forms = 0, by_affine = 0, by_interval = 0, leaves = 0;
  nlohmann::json counterexample = nullptr, merged_from = nlohmann::json::array(), boxes = nlohmann::json::array();
  double ce_r = -kInf;
  for (const Shard& s : shards) {
    const JsonNode d(s.doc, "", s.file);
    const double w = total > 0 ? s.volume / total : 0;
    cf += w * d.at("certified_fraction").number();
    vf += w * d.at("violated_fraction").number();
    uf += w * d.at("undecided_fraction").number();
    ccf += w * bound_of(d, "cut_certified_fraction", 0);
    cvf += w * bound_of(d, "cut_violated_fraction", 0);
    r_upper = std::max(r_upper, bound_of(d, "r_upper_bound", kInf));
    eig_min = std::min(eig_min, bound_of(d, "metric_eig_min_lower", -kInf));
    eig_max = std::max(eig_max, bound_of(d, "metric_eig_max_upper", kInf));
    bu = std::max(bu, bound_of(d, "b_u_upper", kInf));
    bw = std::max(bw, bound_of(d, "b_w_upper", kInf));
    if (const auto c = d.find("certified_set")) {
      any_cset = true;
      cset.r_upper = std::max(cset.r_upper, bound_of(*c, "r_upper_bound", kInf));
      cset.metric_eig_min_lower = std::min(cset.metric_eig_min_lower, bound_of(*c, "metric_eig_min_lower", -kInf));
      cset.metric_eig_max_upper = std::max(cset.metric_eig_max_upper, bound_of(*c, "metric_eig_max_upper", kInf));
      cset.b_u_upper = std::max(cset.b_u_upper, bound_of(*c, "b_u_upper", kInf));
      cset.b_w_upper = std::max(cset.b_w_upper, bound_of(*c, "b_w_upper", kInf));
    }
    if (const auto c = d.find("counterexample")) {
      const double r = c->at("r_lower_bound").number();
      if (r > ce_r) ce_r = r, counterexample = c->value();
    }
    bounded += d.at("boxes_bounded").integer();
    from_forms += bound_of(d, "boxes_bounded_from_parent_forms", 0);
    if (const auto by = d.find("boxes_decided_by")) {
      by_affine += by->at("affine").integer();
      by_interval += by->at("interval").integer();
    }
    const std::string sr = d.at("stop_reason").string();
    if (sr != "complete" && complete) complete = false, stop = sr;
    wall = std::max(wall, d.at("wall_time_s").number());
    const nlohmann::json& bx = s.doc.at("boxes");
    leaves += static_cast<long>(bx.size());
    for (const auto& b : bx) boxes.push_back(b);
    merged_from.push_back({{"file", s.file},
                           {"sha256", sha256_hex(file_bytes(s.file))},
                           {"shard", s.index},
                           {"volume_fraction_of_domain", s.volume},
                           {"boxes_bounded", d.at("boxes_bounded").integer()},
                           {"stop_reason", sr},
                           {"wall_time_s", d.at("wall_time_s").number()}});
  }
  out["certified_fraction"] = cf;
  out["violated_fraction"] = vf;
  out["undecided_fraction"] = uf;
  out["cut_certified_fraction"] = ccf;
  out["cut_violated_fraction"] = cvf;
  out["r_upper_bound"] = bound_or_null(r_upper);
  out["metric_eig_min_lower"] = bound_or_null(eig_min);
  out["metric_eig_max_upper"] = bound_or_null(eig_max);
  out["b_u_upper"] = bound_or_null(bu);
  out["b_w_upper"] = bound_or_null(bw);
  out["certified_set"] = any_cset ? nlohmann::json{{"r_upper_bound", bound_or_null(cset.r_upper)},
                                                   {"metric_eig_min_lower", bound_or_null(cset.metric_eig_min_lower)},
                                                   {"metric_eig_max_upper", bound_or_null(cset.metric_eig_max_upper)},
                                                   {"b_u_upper", bound_or_null(cset.b_u_upper)},
                                                   {"b_w_upper", bound_or_null(cset.b_w_upper)}}
                                  : nlohmann::json(nullptr);
  out["counterexample"] = counterexample;
  out["boxes_bounded"] = bounded;
  out["boxes_bounded_from_parent_forms"] = from_forms;
  out["boxes_decided_by"] = {{"affine", by_affine}, {"interval", by_interval}};
  out["leaves"] = leaves;
  out["stop_reason"] = stop;
  out["wall_time_s"] = wall;
  out["merged_from"] = merged_from;
  out["boxes"] = std::move(boxes);

  MergeResult res;
  res.shards = N;
  res.join_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Proven again as a whole, from a scratch file.
  const std::string scratch = options.scratch_file.empty() ? std::string("merge.scratch.json") : options.scratch_file;
  {
    std::ofstream o(scratch, std::ios::binary | std::ios::trunc);
    o << out.dump() << "\n";
    if (!o) {
      std::remove(scratch.c_str());
      throw InputError(scratch, "", "cannot write the joined certificate to check it", "check the directory");
    }
  }
  const auto t1 = std::chrono::steady_clock::now();
  RecheckOptions ro;
  ro.data_file = options.data_file;
  try {
    res.recheck = recheck_certificate(model, scratch, ro);
  } catch (...) {
    std::remove(scratch.c_str());
    throw;
  }
  std::remove(scratch.c_str());
  res.recheck_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  if (!res.recheck.confirmed) {
    std::string why;
    for (const std::string& p : res.recheck.problems) why += "\n  " + p;
    throw CheckFailed("the joined certificate was not confirmed by recheck; nothing written" + why);
  }
  res.certificate = std::move(out);
  return res;
}

}  // namespace asnde
