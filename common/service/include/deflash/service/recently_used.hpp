#pragma once
// A map of at most `capacity` entries that drops the least recently used one when full.
#include <algorithm>
#include <cstddef>
#include <deque>
#include <map>
#include <string>
#include <utility>

namespace deflash::service {

template <typename Value>
class RecentlyUsed {
 public:
  explicit RecentlyUsed(std::size_t capacity) : capacity_(std::max<std::size_t>(capacity, 1)) {}

  // The entry of `key`, now the most recently used; nullptr when absent.
  const Value* find(const std::string& key) {
    const auto found = entries_.find(key);
    if (found == entries_.end()) return nullptr;
    touch(key);
    return &found->second;
  }
  // Adds or replaces the entry of `key` as the most recently used; the least recently used ones go beyond
  // the capacity.
  void put(const std::string& key, Value value) {
    entries_[key] = std::move(value);
    touch(key);
    while (order_.size() > capacity_) {
      entries_.erase(order_.front());
      order_.pop_front();
    }
  }
  bool contains(const std::string& key) const { return entries_.count(key) != 0; }
  std::size_t size() const { return entries_.size(); }

 private:
  void touch(const std::string& key) {
    if (const auto at = std::find(order_.begin(), order_.end(), key); at != order_.end()) order_.erase(at);
    order_.push_back(key);
  }

  std::size_t capacity_;
  std::map<std::string, Value> entries_;
  std::deque<std::string> order_;  // keys, most recently used last
};

}  // namespace deflash::service
