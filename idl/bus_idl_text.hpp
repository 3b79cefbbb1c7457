#pragma once
// The bus contract as one self-contained OMG IDL text: every file of idl/ with its includes inlined. It is
// the schema of every channel of an audit recording (MCAP schema encoding "omgidl"), so that a reader
// decodes the recorded samples with nothing but the recording.
namespace deflash::bus {
const char* idl_text() noexcept;
}  // namespace deflash::bus
