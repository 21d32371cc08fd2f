#pragma once
// SHA-256 (FIPS 180-4) of a byte string, as lowercase hex. Identifies the exact
// checkpoint an audit was made of; small enough not to warrant a crypto library.
#include <string>

namespace asnde {

std::string sha256_hex(const std::string& bytes);

}  // namespace asnde
