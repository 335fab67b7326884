# Who may join a wall: a shared secret that tiles and client prove to each
# other (HMAC-SHA256 over fresh challenges, OpenSSL's libcrypto) before any
# frame. Used by the client (the client-only build too) and the servers.
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)
add_library(tessera_auth STATIC shared_secret.cpp)
target_link_libraries(tessera_auth
  PUBLIC tessera_common
  PRIVATE OpenSSL::Crypto tessera_warnings)
