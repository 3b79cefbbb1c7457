#pragma once
// Reading one mapping of the configuration file: every key must be known (a misspelt key is an error,
// not a silently ignored setting), and every value is checked for its type as it is read.
#include <set>
#include <type_traits>
#include <utility>
#include <string>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

#include "deflash/core/error.hpp"

namespace deflash::pipeline {

class YamlSection {
 public:
  // key_list: the file that lists every valid key, named when a key is unknown.
  YamlSection(const YAML::Node& node, std::string path, std::string key_list = "deploy/config/pipeline.example.yaml")
      : node_(node), path_(std::move(path)), key_list_(std::move(key_list)) {
    require(!node_ || node_.IsNull() || node_.IsMap(), path_ + ": expected a mapping of settings");
  }

  // Reads `key` into value when present; throws naming the key and what was expected.
  template <typename T>
  void read(const std::string& key, T& value) {
    seen_.insert(key);
    if (!node_ || !node_.IsMap() || !node_[key]) return;
    try {
      value = node_[key].as<T>();
    } catch (const YAML::Exception&) {
      throw Error(path_ + "." + key + ": expected " + expected<T>() + ", got '" + YAML::Dump(node_[key]) + "'");
    }
  }

  void read_vector(const std::string& key, Eigen::Vector3d& value) {
    seen_.insert(key);
    if (!node_ || !node_.IsMap() || !node_[key]) return;
    const YAML::Node list = node_[key];
    require(list.IsSequence() && list.size() == 3, path_ + "." + key + ": expected a list of 3 numbers [x, y, z]");
    for (std::size_t i = 0; i < 3; ++i) {
      try {
        value[Eigen::Index(i)] = list[i].as<double>();
      } catch (const YAML::Exception&) {
        throw Error(path_ + "." + key + ": expected a list of 3 numbers [x, y, z]");
      }
    }
  }

  YamlSection section(const std::string& key) {
    seen_.insert(key);
    return YamlSection(node_ && node_.IsMap() ? node_[key] : YAML::Node(), path_ + "." + key, key_list_);
  }

  // The raw node of `key` (null when absent), for a sub-document another reader parses.
  YAML::Node node(const std::string& key) {
    seen_.insert(key);
    return node_ && node_.IsMap() ? node_[key] : YAML::Node(YAML::NodeType::Undefined);
  }
  const std::string& path() const noexcept { return path_; }

  // Call after reading: a key nobody asked for is a typo or a setting of another version.
  void reject_unknown() const {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& entry : node_) {
      require(entry.first.IsScalar(), path_ + ": a setting's name must be a plain word, got '" +
                                          YAML::Dump(entry.first) + "'");
      const std::string key = entry.first.Scalar();
      require(seen_.count(key) != 0,
              path_ + "." + key + ": unknown setting (every key: " + key_list_ + ")");
    }
  }

 private:
  template <typename T>
  static const char* expected() {
    if constexpr (std::is_same_v<T, bool>) return "true or false";
    else if constexpr (std::is_integral_v<T>) return "an integer";
    else if constexpr (std::is_floating_point_v<T>) return "a number";
    else if constexpr (std::is_same_v<T, std::string>) return "a string";
    else return "a list of numbers";
  }

  YAML::Node node_;
  std::string path_;
  std::string key_list_;
  std::set<std::string> seen_;
};

}  // namespace deflash::pipeline
