// libFuzzer target for quadcrld's request parser and validator: any input must either parse
// into a request or be refused with a ProtocolError — never crash, hang, leak or throw
// anything else (ASan and UBSan watch). Run by .ci/run for a bounded time:
//   build/fuzz/fuzz_request -max_total_time=60 -max_len=70000 test/fuzz/corpus
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "daemon/quadcrld/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    quadcrl::daemon::parse_request(std::string_view(reinterpret_cast<const char*>(data), size));
  } catch (const quadcrl::daemon::ProtocolError&) {
    // Refused with a code: the expected outcome for most inputs.
  }
  return 0;
}
