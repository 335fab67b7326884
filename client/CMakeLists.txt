find_package(Boost 1.74 REQUIRED COMPONENTS system)
add_executable(tessera-client
  client_main.cpp
)
target_link_libraries(tessera-client PRIVATE
  tessera_image_io tessera_common Boost::system CLI11::CLI11 Threads::Threads tessera_warnings)
