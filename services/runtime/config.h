// A service's configuration file: YAML or JSON, keys bound to typed variables.
//
// A service binds each key it understands to a variable holding its default, then loads the
// file; nested maps become dotted keys (`bus: {sub: [...]}` is `bus.sub`). Every problem is an
// error naming the file, the line and column where known, and the key: a missing file, a syntax
// error, an unknown key (a typo must not be silently ignored), a value of the wrong type. Nothing
// is assigned unless the whole file is valid.
//
//   double rate_hz = 100;
//   std::vector<std::string> inputs;
//   ConfigSchema schema;
//   schema.Bind("rate_hz", &rate_hz, "frames per second");
//   schema.Bind("bus.sub", &inputs, "endpoints to read markers from");
//   if (Status s = schema.LoadFile("tracker.yaml"); !s.ok()) { ... }
//   // e.g. "tracker.yaml:3:10: key 'rate_hz': expected a number, got string \"fast\""
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "services/base/status.h"

namespace mocap::runtime {

enum class ConfigFormat {
  kYaml,
  kJson,
  kFromExtension,  // .json is JSON, anything else YAML
};

class ConfigSchema {
 public:
  void Bind(std::string key, double* value, std::string help = "");
  void Bind(std::string key, int* value, std::string help = "");
  void Bind(std::string key, int64_t* value, std::string help = "");
  void Bind(std::string key, bool* value, std::string help = "");
  void Bind(std::string key, std::string* value, std::string help = "");
  // A list; a single scalar is accepted as a list of one.
  void Bind(std::string key, std::vector<std::string>* value, std::string help = "");
  void Bind(std::string key, std::vector<double>* value, std::string help = "");

  // Reads and applies a file (format from the extension).
  Status LoadFile(const std::filesystem::path& path);
  // Applies text; `source` names it in errors (a file name).
  Status LoadText(std::string_view text, std::string_view source, ConfigFormat format);

  // Bound keys in the order they were bound.
  std::vector<std::string> keys() const;
  // "key (type): help" lines, for --help texts.
  std::vector<std::string> Describe() const;

 private:
  enum class Kind { kDouble, kInt, kInt64, kBool, kString, kStringList, kDoubleList };
  struct Binding {
    std::string key;
    Kind kind;
    void* target;
    std::string help;
  };
  void Add(std::string key, Kind kind, void* target, std::string help);
  std::vector<Binding> bindings_;

  friend struct ConfigLoader;
};

}  // namespace mocap::runtime
