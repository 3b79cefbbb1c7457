#include "deflash/dds/serialized.hpp"

#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <algorithm>
#include <cstring>
#include <memory>

#include "deflash/dds/error.hpp"

namespace deflash::dds {
namespace {

struct SerdataUnref {
  void operator()(ddsi_serdata* serdata) const noexcept { ddsi_serdata_unref(serdata); }
};
using SerdataRef = std::unique_ptr<ddsi_serdata, SerdataUnref>;

// A taken serdata and a reference to its serialized bytes, in place (Cyclone's default serdata keeps them
// in one piece, header included); both references are dropped with it.
struct SerializedBytes {
  explicit SerializedBytes(ddsi_serdata* taken) : serdata(taken) {
    const std::size_t size = ddsi_serdata_size(serdata);
    referenced = ddsi_serdata_to_ser_ref(serdata, 0, size, &bytes);
    if (bytes.iov_len != size) {  // not in one piece: a copy of our own
      ddsi_serdata_to_ser_unref(referenced, &bytes);
      referenced = nullptr;
      copy.resize(size);
      ddsi_serdata_to_ser(serdata, 0, size, copy.data());
      bytes.iov_base = copy.data();
      bytes.iov_len = static_cast<ddsrt_iov_len_t>(size);
    }
  }
  ~SerializedBytes() {
    if (referenced) ddsi_serdata_to_ser_unref(referenced, &bytes);
    ddsi_serdata_unref(serdata);
  }
  SerializedBytes(const SerializedBytes&) = delete;
  SerializedBytes& operator=(const SerializedBytes&) = delete;

  ddsi_serdata* serdata;
  ddsi_serdata* referenced = nullptr;
  ddsrt_iovec_t bytes{};
  std::vector<std::uint8_t> copy;
};

// The RTPS encapsulation header: representation identifier (big endian) and options.
struct Encapsulation {
  std::uint32_t xcdr_version;
  bool little_endian;
};

bool encapsulation_of(const std::uint8_t* cdr, std::size_t size, Encapsulation& out) {
  if (size < 4) return false;
  const unsigned identifier = (unsigned{cdr[0]} << 8) | cdr[1];
  switch (identifier) {
    case 0x0000: case 0x0001: case 0x0002: case 0x0003:  // CDR, PL_CDR
      out.xcdr_version = 1;
      break;
    case 0x0006: case 0x0007: case 0x0008: case 0x0009: case 0x000a: case 0x000b:  // CDR2, D_CDR2, PL_CDR2
      out.xcdr_version = 2;
      break;
    default:
      return false;
  }
  out.little_endian = (identifier & 1u) != 0;
  return true;
}

constexpr bool host_is_little_endian() noexcept {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
  return false;
#else
  return true;
#endif
}

}  // namespace

AnyTopic::AnyTopic(const Participant& participant, const TopicEntry& entry)
    : entry_(&entry), entity_(detail::create_topic(participant, *entry.descriptor, entry.name, nullptr)) {}

SerializedReader::SerializedReader(const Participant& participant, const AnyTopic& topic, const Qos& qos)
    : core_(participant, topic.handle(), topic.name(), qos) {}

std::size_t SerializedReader::take(std::vector<SerializedSample>& out, std::uint32_t max_samples) {
  std::vector<ddsi_serdata*> serdata(max_samples, nullptr);
  std::vector<dds_sample_info_t> infos(max_samples);
  const dds_return_t taken = check(dds_takecdr(core_.handle(), serdata.data(), max_samples, infos.data(), DDS_ANY_STATE),
                                   "taking from topic '" + core_.topic_name() + "'");
  for (std::size_t i = 0; i < static_cast<std::size_t>(taken); ++i) {
    auto owner = std::make_shared<SerializedBytes>(serdata[i]);
    if (!infos[i].valid_data) continue;
    SerializedSample sample;
    sample.data_ = static_cast<const std::uint8_t*>(owner->bytes.iov_base);
    sample.size_ = owner->bytes.iov_len;
    sample.owner_ = std::move(owner);
    sample.source_timestamp = infos[i].source_timestamp;
    sample.publication_handle = infos[i].publication_handle;
    out.push_back(std::move(sample));
  }
  return static_cast<std::size_t>(taken);
}

SerializedWriter::SerializedWriter(const Participant& participant, const AnyTopic& topic, const Qos& qos)
    : descriptor_(topic.entry().descriptor), core_(participant, topic.handle(), topic.name(), qos) {}

void SerializedWriter::write(const std::vector<std::uint8_t>& cdr, dds_time_t source_timestamp) {
  // dds_writecdr needs a serdata of the topic's own sertype, which Cyclone 0.10 has no public way to reach;
  // decoding and writing the struct gives the same bytes on the wire.
  std::vector<unsigned char> sample(descriptor_->m_size, 0);
  if (!detail::deserialize(*descriptor_, cdr.data(), cdr.size(), sample.data())) {
    detail::free_contents(sample.data(), *descriptor_);
    throw deflash::Error("writing to topic '" + core_.topic_name() + "': the " + std::to_string(cdr.size()) +
                         " bytes are not a valid " + descriptor_->m_typename);
  }
  try {
    core_.write(sample.data(), source_timestamp);
  } catch (...) {
    detail::free_contents(sample.data(), *descriptor_);
    throw;
  }
  detail::free_contents(sample.data(), *descriptor_);
}

namespace detail {

bool deserialize(const dds_topic_descriptor_t& descriptor, const std::uint8_t* cdr, std::size_t size, void* sample) {
  Encapsulation encapsulation{};
  if (!encapsulation_of(cdr, size, encapsulation) || size - 4 > UINT32_MAX) return false;
  // Normalizing checks lengths and offsets against the buffer, and byte-swaps in place: on a copy. The
  // zeros after it are for Cyclone 0.10.2's reader, which can read a few bytes past the end of a crafted
  // sample that normalizing accepted (a member cut by its struct's DHEADER): they keep such reads inside
  // the copy. Recordings are decoded only once their digests verify (docs/audit.md).
  constexpr std::size_t kPadding = 64;
  std::vector<char> body(size - 4 + kPadding, 0);
  std::copy(cdr + 4, cdr + size, body.begin());
  const auto body_size = static_cast<std::uint32_t>(size - 4);
  std::uint32_t end = 0;
  const bool byte_swap = encapsulation.little_endian != host_is_little_endian();
  if (dds_stream_normalize_data(body.data(), &end, body_size, byte_swap, encapsulation.xcdr_version,
                                descriptor.m_ops) == nullptr) {
    return false;
  }
  dds_istream_t stream{reinterpret_cast<const unsigned char*>(body.data()), body_size, 0, encapsulation.xcdr_version};
  dds_stream_read(&stream, static_cast<char*>(sample), descriptor.m_ops);
  return true;
}

void free_contents(void* sample, const dds_topic_descriptor_t& descriptor) noexcept {
  dds_sample_free(sample, &descriptor, DDS_FREE_CONTENTS);
}

}  // namespace detail

}  // namespace deflash::dds
