// The front-end library's translation unit until its sources land (issue: image front end).
namespace vif::frontend {
const char* LibraryName() { return "vif_frontend"; }
}  // namespace vif::frontend
