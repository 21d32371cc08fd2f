#pragma once
// asnde-audit as a library: the umbrella header. A CMake project links it with
//
//     find_package(asnde_audit CONFIG REQUIRED)
//     target_link_libraries(app PRIVATE asnde::asnde)
//
// (or one layer: asnde::models, asnde::sampling, asnde::verify, asnde::reports).
#include "asnde/version.hpp"

// models/: checkpoints and the residual S at points.
#include "models/checkpoint.hpp"
#include "models/batched_residual.hpp"
#include "models/error.hpp"
#include "models/residual.hpp"

// sampling/: point sets and the sampled audit (evidence).
#include "sampling/point_set.hpp"
#include "sampling/sample_audit.hpp"
#include "sampling/sampler.hpp"

// verify/: the worst-case search, the verifier, recheck, shards (proof).
#include "verify/branch_and_bound.hpp"
#include "verify/max_bound.hpp"
#include "verify/merge.hpp"
#include "verify/recheck.hpp"
#include "verify/region.hpp"
#include "verify/shards.hpp"
#include "verify/worst_case.hpp"

// reports/: the documents (audit, certificate, worst case) and the full audit.
#include "reports/cert_json.hpp"
#include "reports/full_audit.hpp"
#include "reports/worst_json.hpp"
