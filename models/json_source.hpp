#pragma once
// Reading a JSON document with every value addressed by its JSON pointer, so that
// each validation error can say exactly where it is: file, path, expected, found.
//
// JsonNode is a cheap view (a reference to a value inside a parsed document, its
// path and the file name). Its accessors check types, shapes and finiteness and
// throw InputError with the path on any mismatch.
#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include <functional>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include "models/error.hpp"

namespace asnde {

/// Parses a JSON file. Syntax errors (including the NaN / Infinity tokens that
/// Python's json module writes for non-finite floats, and truncated files) are
/// reported with the byte offset, line, column and the JSON path being read.
nlohmann::json parse_json_file(const std::string& file);

/// A file whose top-level members `array_keys` are long arrays (a certificate's
/// boxes, a state's leaves and queue): read as it streams in, each element of
/// those arrays handed to `each` (with the member's key and its index) when it
/// ends and then dropped, so the tree never holds them; the members stay, as
/// empty arrays. Errors as parse_json_file's; exceptions from `each` propagate
/// (it should not throw nlohmann's: they read as a syntax error).
nlohmann::json parse_json_file_streaming(
    const std::string& file, const std::vector<std::string>& array_keys,
    const std::function<void(const std::string&, nlohmann::json&, std::size_t)>& each);

/// parse_json_file for text already in memory (tests, stdin). `file` names it in errors.
nlohmann::json parse_json_text(const std::string& text, const std::string& file);

class JsonNode {
 public:
  JsonNode(const nlohmann::json& value, std::string path, const std::string& file)
      : value_(&value), path_(std::move(path)), file_(&file) {}

  const nlohmann::json& value() const { return *value_; }
  const std::string& path() const { return path_; }
  const std::string& file() const { return *file_; }

  /// A required member of an object.
  JsonNode at(const std::string& key) const;
  /// An optional member; nullopt when absent (a JSON null counts as absent).
  std::optional<JsonNode> find(const std::string& key) const;
  /// Element i of an array.
  JsonNode at(std::size_t i) const;
  bool has(const std::string& key) const;

  void expect_object() const;
  /// An array; with `size` >= 0 it must have exactly that many elements.
  std::size_t expect_array(long size = -1, const std::string& what = "") const;

  double number() const;                 ///< a finite number
  long integer() const;                  ///< an integral number
  std::string string() const;
  bool boolean() const;                  ///< true or false
  /// A vector of finite numbers of length `size` (any length when size < 0).
  Eigen::VectorXd vector(long size = -1, const std::string& what = "") const;
  /// A row-major matrix (array of rows) of finite numbers. rows/cols < 0: any.
  Eigen::MatrixXd matrix(long rows = -1, long cols = -1, const std::string& what = "") const;

  /// Warns on stderr about members not in `known` (a typo would otherwise be ignored).
  void warn_unknown_keys(std::initializer_list<const char*> known) const;

  /// Throws InputError at this node.
  [[noreturn]] void fail(const std::string& problem, const std::string& fix = {}) const;

 private:
  const nlohmann::json* value_;
  std::string path_;
  const std::string* file_;
};

/// "an array of 3 elements", "the string \"tanh\"", ...: how a value is named in errors.
std::string describe_json(const nlohmann::json& v);

/// Escapes a key for use in a JSON pointer (RFC 6901).
std::string json_pointer_escape(const std::string& key);

}  // namespace asnde
