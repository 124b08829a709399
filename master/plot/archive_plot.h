// PNG pictures of an archive, drawn with cairo.
#pragma once

#include <string>

#include "common/tasks/task_spec.h"
#include "master/archive/archive.h"

namespace qdfleet {

// Largest descriptor dimension plot_archive draws (three nested levels of 2-D grids).
constexpr int kMaxPlotDescriptorDim = 6;

// Picture of elite fitness over the descriptor space, with axes, ticks, labels, a title,
// a subtitle with the archive's metrics and a colour bar (viridis; empty cells light grey).
//  * 2-D: every pixel is coloured by the cell its descriptor falls in, so a grid shows
//    squares and a CVT its Voronoi cells (outlined up to 4,096 cells).
//  * 1-D and 3-D to 6-D: nested grids, as QDax's multidimensional plot. Descriptors are
//    paired (1,2), (3,4), (5,6) (an odd last dimension is paired with a dummy of one bin);
//    the outer pair picks a block, the inner pair a square inside the block. A grid
//    archive shows each of its cells exactly once; a CVT archive is binned into about
//    cells^(1/d) bins per dimension and each bin shows its best elite.
// Throws ConfigError when the dimension is above kMaxPlotDescriptorDim, std::runtime_error
// when the file cannot be written. Any thread (touches only its arguments).
void plot_archive(const Archive& archive, const TaskSpec& spec, const std::string& title,
                  const std::string& png_path);

}  // namespace qdfleet
