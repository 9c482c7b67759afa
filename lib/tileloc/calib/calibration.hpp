#pragma once
// Floor calibration from picks (tilecalib build), all of it: picks and their grouping, the planar
// camera model and its fit, building the table, its error against the truth, pictures.
#include "tileloc/calib/build.hpp"
#include "tileloc/calib/pictures.hpp"
#include "tileloc/calib/picks.hpp"
#include "tileloc/calib/planar_model.hpp"
#include "tileloc/calib/table_error.hpp"
