# The fleet's transport: LCM on the Asio loop, the bounds check before decoding, message
# authentication and the test-only fault injector.
find_package(OpenSSL REQUIRED)
add_library(qdfleet_wire STATIC
  transport.cc
  wire_guard.cc
  message_auth.cc
  fault_injection.cc
  work_unit.cc
)
target_link_libraries(qdfleet_wire
  PUBLIC qdfleet_common qdfleet_lcm_types Boost::boost Threads::Threads
  PRIVATE OpenSSL::Crypto)
