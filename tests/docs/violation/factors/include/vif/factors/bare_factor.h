#pragma once
/// \file
/// A factor documented in words only: check_math.cmake must name it.
