#pragma once
// Independent re-verification of a certificate written by `verify --boxes`.
// Nothing from the run that made it is trusted; every number the certificate
// claims is recomputed from its leaves and the checkpoint:
//  * the header: the checkpoint's SHA-256, the model's lambda, dimensions and
//    metric kind; the region's domain against the checkpoint's, a tube's cells
//    rebuilt from its data (whose SHA-256 must match) and settings;
//  * the leaves: finite, inside the region, no two overlapping, and their
//    volumes adding up exactly (GMP integers, verify/exact_volume.hpp) to the
//    region's, so that they cover it with no gap;
//  * every leaf bounded again from its coordinates (both bounders; a leaf with a
//    `forms_box` that holds it also from that box's forms restricted to it; where
//    these do not prove a claim, the leaf is halved a few levels and each part
//    proven): its verdict, its r_lower / r_upper, and the region's r_upper_bound,
//    metric and b_u / b_w bounds, and the certified set's constants for the
//    certified leaves;
//  * each cut slice proven again from its forms box and the shares recomputed;
//  * the fractions recomputed from the confirmed leaves (exactly, but for the
//    cut shares) against the claimed ones; a claimed certified fraction of 1 or
//    undecided fraction of 0 must hold exactly; stop_reason "complete" only when
//    no undecided leaf could be split further;
//  * the counterexample proven again (an interval evaluation at the point, or a
//    confirmed violated leaf that holds it); violated leaves without one fail.
// Each claim that fails is named in `problems` and makes `confirmed` false.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "models/checkpoint.hpp"

namespace asnde {

struct RecheckOptions {
  /// The tube's data file; empty: the path the certificate names.
  std::string data_file;
  /// Halvings of a leaf whose own bounds do not prove a claim (0: none).
  int split_depth = 6;
};

/// The model a certificate speaks of: the checkpoint's, on the box the
/// certificate's region states when its run had one given with --domain
/// (domain_source); domain_overridden says which.
Model model_for_certificate(const Model& checkpoint, const nlohmann::json& doc, const std::string& file);

struct RecheckResult {
  std::string file;
  bool confirmed = false;
  /// The run was on a box given with --domain: checked on the box the
  /// certificate states, not the checkpoint's domain.
  bool domain_from_certificate = false;
  std::size_t boxes = 0, certified_claimed = 0, certified_confirmed = 0, violated_claimed = 0,
              violated_confirmed = 0, undecided = 0, outside_domain = 0, overlapping_pairs = 0;
  std::size_t cuts_claimed = 0, cuts_confirmed = 0;  ///< undecided boxes with a cut
  std::size_t claims_failed = 0;                     ///< headline and per-box claims not proven again
  bool covers_region = false;                        ///< the leaves cover the region exactly
  double certified_volume_fraction_of_domain = 0;  ///< of the confirmed certified boxes and cut parts
  double violated_volume_fraction_of_domain = 0;   ///< of the confirmed violated boxes and cut parts
  double certified_fraction_of_region = 0;         ///< the same, of the region
  double violated_fraction_of_region = 0;
  double claimed_certified_fraction = 0;           ///< the certificate's own figure (of its region)
  std::vector<std::string> problems;               ///< the first few, for the report
  double wall_s = 0;
};

RecheckResult recheck_certificate(const Model& model, const std::string& cert_file, const RecheckOptions& options = {});
nlohmann::json recheck_json(const RecheckResult& r);
std::string recheck_summary(const RecheckResult& r);

}  // namespace asnde
