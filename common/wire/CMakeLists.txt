# The fleet's transport: LCM on the Asio loop, the bounds check before decoding, message
# authentication and the test-only fault injector.
find_package(OpenSSL REQUIRED)
add_library(qdfleet_wire STATIC
  transport.cc
  wire_guard.cc
  message_auth.cc
  fault_injection.cc
  work_unit.cc
  variation_unit.cc
  agent_training.cc
  own_address.cc
  udpm_sender.cc
)
target_link_libraries(qdfleet_wire
  PUBLIC qdfleet_common qdfleet_variation qdfleet_lcm_types Boost::boost Threads::Threads
  PRIVATE OpenSSL::Crypto)

if(QDFLEET_SANITIZE)
  # UBSan's vptr check fires inside LCM's own header (lcm-cpp-impl.hpp,
  # LCMMHUntypedSubscription::cb_func casts its untyped handler) on every delivered message,
  # before any of our code: off for the one file that instantiates LCM's subscriptions.
  set_source_files_properties(transport.cc PROPERTIES COMPILE_OPTIONS -fno-sanitize=vptr)
endif()
