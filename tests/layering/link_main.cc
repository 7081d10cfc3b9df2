// Linked with every object of one vif library and only the libraries it declares
// (tests/CMakeLists.txt, layer_link_*): an undefined symbol there is a call into a layer
// the library does not link, so the build fails.
int main() { return 0; }
