#pragma once
/// \file
/// A model header with its formula, \f$ x \boxplus \delta \f$: check_math.cmake passes it.
