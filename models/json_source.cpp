#include "models/json_source.hpp"

#include <algorithm>
#include <functional>

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>

namespace asnde {

InputError::InputError(std::string file, std::string where, std::string problem, std::string fix)
    : std::runtime_error([&] {
        std::string m = file;
        if (!where.empty()) m += ": " + where;
        m += ": " + problem;
        if (!fix.empty()) m += "\n  fix: " + fix;
        return m;
      }()),
      file_(std::move(file)),
      where_(std::move(where)),
      problem_(std::move(problem)),
      fix_(std::move(fix)) {}

std::string printable(const std::string& s) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  auto escape = [&](unsigned char c) {
    out += "\\x";
    out += hex[c >> 4];
    out += hex[c & 15];
  };
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7f) {
      escape(c);
      ++i;
      continue;
    }
    if (c < 0x80) {
      out += static_cast<char>(c);
      ++i;
      continue;
    }
    // A UTF-8 sequence: its length from the lead byte, continuation bytes
    // 10xxxxxx, no overlong two-byte form; anything else is escaped bytewise.
    const std::size_t len = c >= 0xc2 && c <= 0xdf ? 2 : c >= 0xe0 && c <= 0xef ? 3 : c >= 0xf0 && c <= 0xf4 ? 4 : 0;
    bool ok = len > 0 && i + len <= s.size();
    for (std::size_t k = 1; ok && k < len; ++k) ok = (static_cast<unsigned char>(s[i + k]) & 0xc0) == 0x80;
    if (!ok) {
      escape(c);
      ++i;
      continue;
    }
    out.append(s, i, len);
    i += len;
  }
  return out;
}

namespace {

// Follows the SAX events of a parse up to its error, to name the JSON path at
// which the document stopped being valid.
class PathTracker : public nlohmann::json_sax<nlohmann::json> {
 public:
  std::string path() const {
    std::string p;
    for (const Frame& f : stack_) {
      if (f.array)
        p += "/" + std::to_string(f.index);
      else if (f.has_key)
        p += "/" + json_pointer_escape(f.key);
    }
    return p.empty() ? "/" : p;
  }

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override {
    stack_.push_back({false, 0, false, {}});
    return true;
  }
  bool key(string_t& k) override {
    stack_.back().key = k;
    stack_.back().has_key = true;
    return true;
  }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override {
    stack_.push_back({true, 0, false, {}});
    return true;
  }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override {
    return false;
  }

 private:
  struct Frame {
    bool array;
    std::size_t index;
    bool has_key;
    std::string key;
  };
  bool value() {
    if (!stack_.empty() && stack_.back().array) ++stack_.back().index;
    return true;
  }
  bool close() {
    stack_.pop_back();
    return value();
  }
  std::vector<Frame> stack_;
};

void line_column(const std::string& text, std::size_t offset, std::size_t& line, std::size_t& col) {
  line = 1;
  col = 1;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
}

}  // namespace

nlohmann::json parse_json_text(const std::string& text, const std::string& file) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    PathTracker tracker;
    nlohmann::json::sax_parse(text, &tracker);
    // nlohmann's byte is 1-based and points just past the offending token start.
    const std::size_t offset = e.byte == 0 ? 0 : e.byte - 1;
    std::size_t line = 0, col = 0;
    line_column(text, offset, line, col);
    std::ostringstream where;
    where << tracker.path() << " (line " << line << ", column " << col << ")";

    std::string problem = "not valid JSON: ";
    std::string fix = "check the file was written completely by a JSON writer";
    // Find the token the parser stopped on (it reports the byte after its first character).
    std::size_t tok = offset;
    while (tok > 0 && (std::isalpha(static_cast<unsigned char>(text[tok - 1])) || text[tok - 1] == '-'))
      --tok;
    const std::string rest = text.substr(tok, 9);
    if (text.find_first_not_of(" \t\r\n") == std::string::npos) {
      problem += "the file is empty";
      fix = "write the checkpoint again; the file has no content";
    } else if (const char* token = rest.rfind("NaN", 0) == 0            ? "NaN"
                                   : rest.rfind("-Infinity", 0) == 0 ? "-Infinity"
                                   : rest.rfind("Infinity", 0) == 0  ? "Infinity"
                                                                     : nullptr) {
      problem += std::string("found the non-finite number ") + token +
                 "; JSON numbers, and every value of a checkpoint, must be finite";
      fix = "the model holds NaN or Inf (a diverged training run?); export a finite checkpoint "
            "(Python: json.dump(..., allow_nan=False) catches this when writing)";
    } else if (e.id == 101 && offset + 1 >= text.size()) {
      problem += "the document ends early (truncated file?)";
      fix = "the file was cut short; write the checkpoint again";
    } else if (std::string(e.what()).find("number overflow") != std::string::npos) {
      problem += "a number is too large for a double";
      fix = "every value must be a finite double";
    } else {
      problem += e.what();
    }
    throw InputError(file, where.str(), problem, fix);
  } catch (const nlohmann::json::exception& e) {
    // A number beyond a double's range (1e999: out_of_range 406) and the like:
    // the SAX pass names the path at which the parser stopped.
    PathTracker tracker;
    nlohmann::json::sax_parse(text, &tracker);
    const bool overflow = std::string(e.what()).find("number overflow") != std::string::npos;
    throw InputError(file, tracker.path(),
                     overflow ? "not valid JSON: a number is too large for a double"
                              : std::string("not valid JSON: ") + e.what(),
                     "every value must be a finite double");
  }
}

nlohmann::json parse_json_file(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw InputError(file, "", "cannot open the file for reading", "check the path and the permissions");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(file, "", "read error", "check the file system");
  return parse_json_text(ss.str(), file);
}

nlohmann::json parse_json_file_streaming(
    const std::string& file, const std::vector<std::string>& array_keys,
    const std::function<void(const std::string&, nlohmann::json&, std::size_t)>& each) {
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw InputError(file, "", "cannot open the file for reading", "check the path and the permissions");
  std::string top_key;
  std::size_t n = 0;
  bool in_array = false;
  // nlohmann's parser callback: depth 0 is the document, 1 its members, 2 the
  // elements of a member array. Each element of the arrays named is handed over
  // when it ends and then dropped from the tree.
  const nlohmann::json::parser_callback_t cb = [&](int depth, nlohmann::json::parse_event_t event,
                                                   nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    if (depth == 1 && event == E::key) {
      top_key = parsed.get<std::string>();
      in_array = false;
    } else if (depth == 1 && event == E::array_start) {
      in_array = std::find(array_keys.begin(), array_keys.end(), top_key) != array_keys.end();
      n = 0;
    } else if (depth == 2 && in_array && (event == E::object_end || event == E::array_end || event == E::value)) {
      each(top_key, parsed, n++);
      return false;
    }
    return true;
  };
  try {
    nlohmann::json doc = nlohmann::json::parse(in, cb);
    if (in.bad()) throw InputError(file, "", "read error", "check the file system");
    return doc;
  } catch (const nlohmann::json::exception&) {
    // The error's place and kind, as parse_json_file reports them (from the
    // whole text: only on this error path).
    parse_json_file(file);
    throw InputError(file, "", "not valid JSON", "check the file was written completely by a JSON writer");
  }
}

std::string json_pointer_escape(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

std::string describe_json(const nlohmann::json& v) {
  auto shorten = [](std::string s) {
    if (s.size() > 60) s = s.substr(0, 57) + "...";
    return s;
  };
  switch (v.type()) {
    case nlohmann::json::value_t::null:
      return "null";
    case nlohmann::json::value_t::boolean:
      return std::string("the boolean ") + (v.get<bool>() ? "true" : "false");
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
    case nlohmann::json::value_t::number_float:
      return "the number " + shorten(v.dump());
    case nlohmann::json::value_t::string:
      return "the string " + shorten(v.dump());
    case nlohmann::json::value_t::array:
      return "an array of " + std::to_string(v.size()) + (v.size() == 1 ? " element" : " elements");
    case nlohmann::json::value_t::object:
      return "an object with " + std::to_string(v.size()) + (v.size() == 1 ? " key" : " keys");
    default:
      return "a value of an unsupported type";
  }
}

void JsonNode::fail(const std::string& problem, const std::string& fix) const {
  throw InputError(file(), path_.empty() ? "/" : path_, problem, fix);
}

void JsonNode::expect_object() const {
  if (!value_->is_object()) fail("expected an object, found " + describe_json(*value_));
}

bool JsonNode::has(const std::string& key) const {
  return value_->is_object() && value_->contains(key) && !(*value_)[key].is_null();
}

JsonNode JsonNode::at(const std::string& key) const {
  expect_object();
  auto it = value_->find(key);
  if (it == value_->end() || it->is_null())
    fail("missing required key \"" + key + "\"", "add \"" + key + "\" (see the asnde-checkpoint/1 contract)");
  return JsonNode(*it, path_ + "/" + json_pointer_escape(key), file());
}

std::optional<JsonNode> JsonNode::find(const std::string& key) const {
  expect_object();
  auto it = value_->find(key);
  if (it == value_->end() || it->is_null()) return std::nullopt;
  return JsonNode(*it, path_ + "/" + json_pointer_escape(key), file());
}

JsonNode JsonNode::at(std::size_t i) const {
  if (!value_->is_array() || i >= value_->size())
    throw InternalError("JsonNode::at(" + std::to_string(i) + ") outside " + path_);
  return JsonNode((*value_)[i], path_ + "/" + std::to_string(i), file());
}

std::size_t JsonNode::expect_array(long size, const std::string& what) const {
  const std::string label = what.empty() ? "" : " (" + what + ")";
  if (!value_->is_array()) {
    if (size >= 0)
      fail("expected an array of " + std::to_string(size) + " elements" + label + ", found " + describe_json(*value_));
    fail("expected an array" + label + ", found " + describe_json(*value_));
  }
  if (size >= 0 && value_->size() != static_cast<std::size_t>(size))
    fail("expected an array of " + std::to_string(size) + " elements" + label + ", found " + describe_json(*value_));
  return value_->size();
}

double JsonNode::number() const {
  if (!value_->is_number()) fail("expected a number, found " + describe_json(*value_));
  const double d = value_->get<double>();
  if (!std::isfinite(d)) fail("expected a finite number, found " + value_->dump());
  return d;
}

long JsonNode::integer() const {
  if (!value_->is_number()) fail("expected an integer, found " + describe_json(*value_));
  if (value_->is_number_integer()) return value_->get<long>();
  const double d = value_->get<double>();
  if (!std::isfinite(d) || d != std::floor(d) || std::fabs(d) > 1e15)
    fail("expected an integer, found " + describe_json(*value_));
  return static_cast<long>(d);
}

std::string JsonNode::string() const {
  if (!value_->is_string()) fail("expected a string, found " + describe_json(*value_));
  return value_->get<std::string>();
}

bool JsonNode::boolean() const {
  if (!value_->is_boolean()) fail("expected true or false, found " + describe_json(*value_));
  return value_->get<bool>();
}

Eigen::VectorXd JsonNode::vector(long size, const std::string& what) const {
  const std::size_t n = expect_array(size, what);
  Eigen::VectorXd v(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) v[static_cast<Eigen::Index>(i)] = at(i).number();
  return v;
}

Eigen::MatrixXd JsonNode::matrix(long rows, long cols, const std::string& what) const {
  const std::string label = what.empty() ? "" : " (" + what + ")";
  const std::size_t r = expect_array(rows, what.empty() ? "" : what + ": one array per row");
  if (r == 0) return Eigen::MatrixXd(0, cols < 0 ? 0 : cols);
  long c = cols;
  for (std::size_t i = 0; i < r; ++i) {
    const JsonNode row = at(i);
    if (!row.value().is_array())
      row.fail("expected a row (an array of numbers)" + label + ", found " + describe_json(row.value()),
               "matrices are arrays of rows, row-major, as PyTorch's tensor.tolist() writes them");
    if (c < 0) c = static_cast<long>(row.value().size());
    if (row.value().size() != static_cast<std::size_t>(c))
      row.fail("expected a row of " + std::to_string(c) + " numbers" + label + ", found " +
                   describe_json(row.value()),
               "every row of a matrix has the same length (a layer's weight is out x in, like nn.Linear.weight)");
  }
  Eigen::MatrixXd m(static_cast<Eigen::Index>(r), c);
  for (std::size_t i = 0; i < r; ++i) {
    const JsonNode row = at(i);
    for (long j = 0; j < c; ++j) m(static_cast<Eigen::Index>(i), j) = row.at(static_cast<std::size_t>(j)).number();
  }
  return m;
}

void JsonNode::warn_unknown_keys(std::initializer_list<const char*> known) const {
  if (!value_->is_object()) return;
  for (auto it = value_->begin(); it != value_->end(); ++it) {
    bool found = false;
    for (const char* k : known) found = found || it.key() == k;
    if (!found)
      std::cerr << "warning: " << file() << ": " << (path_.empty() ? "" : path_) << "/"
                << json_pointer_escape(it.key()) << ": unknown key ignored\n";
  }
}

}  // namespace asnde
