// A base-layer source that includes the smoother: check_layers.cmake must refuse it.
#include "vif/smoother/smoother.h"
