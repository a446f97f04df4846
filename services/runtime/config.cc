#include "services/runtime/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <sstream>

namespace mocap::runtime {

namespace {

using Json = nlohmann::json;

// One key of the file with its value and where it was written.
struct Leaf {
  std::string key;
  Json value;
  std::string where;                    // "file:line:col" of the value, or "file"
  std::string key_where;                // the same for the key
  std::optional<std::string> plain;     // a YAML plain scalar's text, for string keys
};

std::string Describe(const Json& v) {
  if (v.is_null()) return "no value";
  if (v.is_boolean()) return std::string("boolean ") + (v.get<bool>() ? "true" : "false");
  if (v.is_number()) return "number " + v.dump();
  if (v.is_string()) return "string " + v.dump();
  if (v.is_array()) return "a list";
  return "a map";
}

Json YamlScalar(const YAML::Node& node) {
  const std::string& text = node.Scalar();
  if (node.Tag() == "!") return text;  // quoted: always a string
  static const std::regex integer(R"([-+]?[0-9]+)");
  static const std::regex real(R"([-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?)");
  if (text == "true" || text == "True" || text == "TRUE") return true;
  if (text == "false" || text == "False" || text == "FALSE") return false;
  if (text.empty() || text == "~" || text == "null" || text == "Null") return nullptr;
  if (std::regex_match(text, integer)) {
    try {
      return std::stoll(text);
    } catch (...) {
      return std::stod(text);
    }
  }
  if (std::regex_match(text, real)) return std::stod(text);
  if (text == ".inf" || text == "+.inf") return std::numeric_limits<double>::infinity();
  if (text == "-.inf") return -std::numeric_limits<double>::infinity();
  return text;
}

Json YamlToJson(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Scalar: return YamlScalar(node);
    case YAML::NodeType::Sequence: {
      Json array = Json::array();
      for (const YAML::Node& item : node) array.push_back(YamlToJson(item));
      return array;
    }
    case YAML::NodeType::Map: {
      Json object = Json::object();
      for (const auto& kv : node) object[kv.first.Scalar()] = YamlToJson(kv.second);
      return object;
    }
    default: return nullptr;
  }
}

std::string Where(std::string_view source, const YAML::Mark& mark) {
  if (mark.line < 0) return std::string(source);
  return std::string(source) + ":" + std::to_string(mark.line + 1) + ":" +
         std::to_string(mark.column + 1);
}

}  // namespace

struct ConfigLoader {
  const ConfigSchema& schema;
  std::string source;
  std::vector<Leaf> leaves;

  bool IsBound(const std::string& key) const {
    for (const auto& b : schema.bindings_)
      if (b.key == key) return true;
    return false;
  }

  void FlattenYaml(const YAML::Node& node, const std::string& key, const YAML::Mark& key_mark) {
    if (node.IsMap() && !IsBound(key)) {
      for (const auto& kv : node) {
        const std::string child = key.empty() ? kv.first.Scalar() : key + "." + kv.first.Scalar();
        FlattenYaml(kv.second, child, kv.first.Mark());
      }
      return;
    }
    Leaf leaf{key, YamlToJson(node), Where(source, node.IsNull() ? key_mark : node.Mark()),
              Where(source, key_mark), {}};
    if (node.IsScalar() && node.Tag() != "!") leaf.plain = node.Scalar();
    leaves.push_back(std::move(leaf));
  }

  void FlattenJson(const Json& node, const std::string& key) {
    if (node.is_object() && !IsBound(key)) {
      for (const auto& [name, child] : node.items())
        FlattenJson(child, key.empty() ? name : key + "." + name);
      return;
    }
    leaves.push_back({key, node, source, source, {}});
  }

  Status ParseYaml(std::string_view text) {
    YAML::Node root;
    try {
      root = YAML::Load(std::string(text));
    } catch (const YAML::Exception& e) {
      return InvalidArgument(Where(source, e.mark) + ": YAML syntax error: " + e.msg);
    }
    if (root.IsNull()) return Status::Ok();  // an empty file sets nothing
    if (!root.IsMap())
      return InvalidArgument(Where(source, root.Mark()) +
                             ": expected a map of keys at the top level");
    FlattenYaml(root, "", root.Mark());
    return Status::Ok();
  }

  Status ParseJson(std::string_view text) {
    Json root;
    try {
      root = Json::parse(text);
    } catch (const Json::parse_error& e) {
      std::string what = e.what();
      if (const size_t bracket = what.find("] "); bracket != std::string::npos)
        what = what.substr(bracket + 2);
      return InvalidArgument(source + ": JSON " + what);
    }
    if (root.is_null()) return Status::Ok();
    if (!root.is_object()) return InvalidArgument(source + ": expected an object at the top level");
    FlattenJson(root, "");
    return Status::Ok();
  }

  // Checks `leaf` against its binding and returns the assignment to make, or an error.
  Result<std::function<void()>> Convert(const ConfigSchema::Binding& b, const Leaf& leaf) const {
    using Kind = ConfigSchema::Kind;
    const Json& v = leaf.value;
    auto wrong = [&](const std::string& expected) {
      return InvalidArgument(leaf.where + ": key '" + b.key + "': expected " + expected + ", got " +
                             Describe(v));
    };
    void* target = b.target;
    switch (b.kind) {
      case Kind::kDouble: {
        if (!v.is_number()) return wrong("a number");
        const double d = v.get<double>();
        return std::function<void()>([target, d] { *static_cast<double*>(target) = d; });
      }
      case Kind::kInt:
      case Kind::kInt64: {
        if (!v.is_number_integer()) return wrong("an integer");
        const int64_t i = v.get<int64_t>();
        if (b.kind == Kind::kInt) {
          if (i < std::numeric_limits<int>::min() || i > std::numeric_limits<int>::max())
            return wrong("an integer within 32 bits");
          return std::function<void()>([target, i] { *static_cast<int*>(target) = static_cast<int>(i); });
        }
        return std::function<void()>([target, i] { *static_cast<int64_t*>(target) = i; });
      }
      case Kind::kBool: {
        if (!v.is_boolean()) return wrong("true or false");
        const bool x = v.get<bool>();
        return std::function<void()>([target, x] { *static_cast<bool*>(target) = x; });
      }
      case Kind::kString: {
        std::string s;
        if (v.is_string()) s = v.get<std::string>();
        else if (leaf.plain && !v.is_null()) s = *leaf.plain;  // YAML `id: 3` means "3"
        else return wrong("a string");
        return std::function<void()>([target, s] { *static_cast<std::string*>(target) = s; });
      }
      case Kind::kStringList: {
        std::vector<std::string> list;
        if (v.is_string()) {
          list.push_back(v.get<std::string>());
        } else if (v.is_array()) {
          for (const Json& item : v) {
            if (!item.is_string()) return wrong("a list of strings");
            list.push_back(item.get<std::string>());
          }
        } else {
          return wrong("a list of strings");
        }
        return std::function<void()>(
            [target, list] { *static_cast<std::vector<std::string>*>(target) = list; });
      }
      case Kind::kDoubleList: {
        std::vector<double> list;
        if (v.is_number()) {
          list.push_back(v.get<double>());
        } else if (v.is_array()) {
          for (const Json& item : v) {
            if (!item.is_number()) return wrong("a list of numbers");
            list.push_back(item.get<double>());
          }
        } else {
          return wrong("a list of numbers");
        }
        return std::function<void()>(
            [target, list] { *static_cast<std::vector<double>*>(target) = list; });
      }
    }
    return Internal("unhandled config kind");
  }

  Status Apply() {
    std::vector<std::function<void()>> assignments;
    std::vector<std::string> errors;
    for (const Leaf& leaf : leaves) {
      const ConfigSchema::Binding* binding = nullptr;
      for (const auto& b : schema.bindings_)
        if (b.key == leaf.key) binding = &b;
      if (binding == nullptr) {
        std::string known;
        for (const auto& b : schema.bindings_) known += (known.empty() ? "" : ", ") + b.key;
        errors.push_back(leaf.key_where + ": unknown key '" + leaf.key + "' (known keys: " +
                         (known.empty() ? "none" : known) + ")");
        continue;
      }
      Result<std::function<void()>> assign = Convert(*binding, leaf);
      if (!assign.ok()) errors.push_back(assign.status().message());
      else assignments.push_back(std::move(assign.value()));
    }
    if (!errors.empty()) {
      std::string message = errors.front();
      for (size_t i = 1; i < errors.size(); ++i) message += "; " + errors[i];
      return InvalidArgument(message);
    }
    for (auto& assign : assignments) assign();
    return Status::Ok();
  }
};

void ConfigSchema::Add(std::string key, Kind kind, void* target, std::string help) {
  for (Binding& b : bindings_) {
    if (b.key == key) {
      b = {std::move(key), kind, target, std::move(help)};
      return;
    }
  }
  bindings_.push_back({std::move(key), kind, target, std::move(help)});
}

void ConfigSchema::Bind(std::string key, double* v, std::string help) { Add(std::move(key), Kind::kDouble, v, std::move(help)); }
void ConfigSchema::Bind(std::string key, int* v, std::string help) { Add(std::move(key), Kind::kInt, v, std::move(help)); }
void ConfigSchema::Bind(std::string key, int64_t* v, std::string help) { Add(std::move(key), Kind::kInt64, v, std::move(help)); }
void ConfigSchema::Bind(std::string key, bool* v, std::string help) { Add(std::move(key), Kind::kBool, v, std::move(help)); }
void ConfigSchema::Bind(std::string key, std::string* v, std::string help) { Add(std::move(key), Kind::kString, v, std::move(help)); }
void ConfigSchema::Bind(std::string key, std::vector<std::string>* v, std::string help) { Add(std::move(key), Kind::kStringList, v, std::move(help)); }
void ConfigSchema::Bind(std::string key, std::vector<double>* v, std::string help) { Add(std::move(key), Kind::kDoubleList, v, std::move(help)); }

Status ConfigSchema::LoadFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    return NotFound("config file '" + path.string() + "' does not exist");
  if (std::filesystem::is_directory(path, ec))
    return InvalidArgument("config file '" + path.string() + "' is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("config file '" + path.string() + "' cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  return LoadText(text.str(), path.string(), ConfigFormat::kFromExtension);
}

Status ConfigSchema::LoadText(std::string_view text, std::string_view source, ConfigFormat format) {
  if (format == ConfigFormat::kFromExtension)
    format = std::string_view(source).ends_with(".json") ? ConfigFormat::kJson : ConfigFormat::kYaml;
  ConfigLoader loader{*this, std::string(source), {}};
  const Status parsed = format == ConfigFormat::kJson ? loader.ParseJson(text) : loader.ParseYaml(text);
  if (!parsed.ok()) return parsed;
  return loader.Apply();
}

std::vector<std::string> ConfigSchema::keys() const {
  std::vector<std::string> keys;
  for (const Binding& b : bindings_) keys.push_back(b.key);
  return keys;
}

std::vector<std::string> ConfigSchema::Describe() const {
  static const char* kNames[] = {"number", "integer", "integer", "boolean", "string",
                                 "list of strings", "list of numbers"};
  std::vector<std::string> lines;
  for (const Binding& b : bindings_)
    lines.push_back(b.key + " (" + kNames[static_cast<int>(b.kind)] + "): " + b.help);
  return lines;
}

}  // namespace mocap::runtime
