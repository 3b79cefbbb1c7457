#pragma once
// Reader<T>: receives samples of bus type T.
//
//   if (reader.wait_for_data(std::chrono::seconds(1))) {
//     for (const auto& [cloud, info] : reader.take()) {   // valid samples only, straight from the loan
//       decode(elements(cloud.cloud.payload));             // no copy of the payload
//     }
//   }                                                      // loan returned here
//
// take() loans the samples from Cyclone (dds_take into loaned buffers); the LoanedSamples returns the loan
// when destroyed and must not outlive its Reader (deleting a reader frees what it lent). A Reader may be
// used from several threads (Cyclone locks internally), but only one thread should wait_for_data() on it
// at a time: they would share one waitset.
#include <dds/dds.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "deflash/dds/entity.hpp"
#include "deflash/dds/qos.hpp"

namespace deflash::dds {

namespace detail {
// Samples and infos loaned by one dds_take; returns the loan (dds_return_loan) when destroyed.
class Loan {
 public:
  Loan() noexcept = default;
  Loan(dds_entity_t reader, std::vector<void*> samples, std::vector<dds_sample_info_t> infos,
       std::size_t count) noexcept
      : reader_(reader), samples_(std::move(samples)), infos_(std::move(infos)), count_(count) {}
  Loan(Loan&& other) noexcept;
  Loan& operator=(Loan&& other) noexcept;
  Loan(const Loan&) = delete;
  Loan& operator=(const Loan&) = delete;
  ~Loan() { give_back(); }

  std::size_t size() const noexcept { return count_; }
  const void* sample(std::size_t i) const noexcept { return samples_[i]; }
  const dds_sample_info_t& info(std::size_t i) const noexcept { return infos_[i]; }

 private:
  void give_back() noexcept;

  dds_entity_t reader_ = 0;
  std::vector<void*> samples_;
  std::vector<dds_sample_info_t> infos_;
  std::size_t count_ = 0;
};

// The type-independent part of Reader<T>.
class UntypedReader {
 public:
  UntypedReader(const Participant& participant, dds_entity_t topic, const std::string& topic_name, const Qos& qos);

  bool wait_for_data(std::chrono::nanoseconds timeout);
  Loan take(std::uint32_t max_samples);
  bool wait_for_writers(std::uint32_t count, std::chrono::nanoseconds timeout);
  std::uint32_t matched_writers() const;

  dds_entity_t handle() const noexcept { return reader_.handle(); }
  const std::string& topic_name() const noexcept { return topic_name_; }

 private:
  std::string topic_name_;
  Entity reader_;
  Entity data_waitset_;  // waits on a read condition (any sample state), attached once
};
}  // namespace detail

// One sample of a take: the data and its sample info. For a sample from operator[], check info.valid_data:
// invalid samples only report an instance state change (disposed, no writers) and carry just the key fields.
template <typename T>
struct LoanedSample {
  const T& data;
  const dds_sample_info_t& info;
};

// The result of Reader<T>::take(). Iterating visits the valid samples only; size() and operator[] cover
// all of them, including the invalid ones that announce instance state changes.
template <typename T>
class LoanedSamples {
 public:
  explicit LoanedSamples(detail::Loan loan) noexcept : loan_(std::move(loan)) {}

  class const_iterator {
   public:
    using iterator_category = std::forward_iterator_tag;
    using value_type = LoanedSample<T>;
    using difference_type = std::ptrdiff_t;
    using pointer = void;
    using reference = LoanedSample<T>;

    const_iterator(const detail::Loan* loan, std::size_t index) noexcept : loan_(loan), index_(index) {
      skip_invalid();
    }
    reference operator*() const noexcept {
      return {*static_cast<const T*>(loan_->sample(index_)), loan_->info(index_)};
    }
    const_iterator& operator++() noexcept {
      ++index_;
      skip_invalid();
      return *this;
    }
    const_iterator operator++(int) noexcept {
      const_iterator before = *this;
      ++*this;
      return before;
    }
    bool operator==(const const_iterator& other) const noexcept { return index_ == other.index_; }
    bool operator!=(const const_iterator& other) const noexcept { return index_ != other.index_; }

   private:
    void skip_invalid() noexcept {
      while (index_ < loan_->size() && !loan_->info(index_).valid_data) ++index_;
    }
    const detail::Loan* loan_;
    std::size_t index_;
  };

  const_iterator begin() const noexcept { return const_iterator(&loan_, 0); }
  const_iterator end() const noexcept { return const_iterator(&loan_, loan_.size()); }

  // All samples taken, valid or not.
  std::size_t size() const noexcept { return loan_.size(); }
  bool empty() const noexcept { return loan_.size() == 0; }
  LoanedSample<T> operator[](std::size_t i) const noexcept {
    return {*static_cast<const T*>(loan_.sample(i)), loan_.info(i)};
  }
  std::size_t valid_count() const noexcept {
    std::size_t count = 0;
    for (std::size_t i = 0; i < loan_.size(); ++i) count += loan_.info(i).valid_data ? 1 : 0;
    return count;
  }

 private:
  detail::Loan loan_;
};

template <typename T>
class Reader {
 public:
  Reader(const Participant& participant, const Topic<T>& topic, const Qos& qos)
      : core_(participant, topic.handle(), topic.name(), qos) {}

  // Waits until the reader holds at least one sample (valid or an instance state change). False on timeout.
  bool wait_for_data(std::chrono::nanoseconds timeout) { return core_.wait_for_data(timeout); }

  // Takes up to `max_samples` samples, loaned (no copy beyond Cyclone's deserialization). Empty if none.
  LoanedSamples<T> take(std::uint32_t max_samples = 64) { return LoanedSamples<T>(core_.take(max_samples)); }

  // Waits until at least `count` writers match this reader (subscription-matched status). False on timeout;
  // throws Error instead if writers were discovered that cannot match (another type under this topic name,
  // or an incompatible QoS).
  bool wait_for_writers(std::uint32_t count, std::chrono::nanoseconds timeout) {
    return core_.wait_for_writers(count, timeout);
  }
  std::uint32_t matched_writers() const { return core_.matched_writers(); }

  dds_entity_t handle() const noexcept { return core_.handle(); }
  const std::string& topic_name() const noexcept { return core_.topic_name(); }

 private:
  detail::UntypedReader core_;
};

}  // namespace deflash::dds
