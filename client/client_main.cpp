// tessera-client: streams cameras to the tile servers and shows or records
// their thumbnails. Everything but this entry point is in tessera_client_lib.
#include "client/client_app.h"

int main(int argc, char** argv) { return tessera::client::runClient(argc, argv); }
