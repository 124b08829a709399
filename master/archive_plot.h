// PNG pictures of an archive, drawn with cairo.
#pragma once

#include <string>

#include "archive.h"
#include "task_spec.h"

namespace qdfleet {

// Heatmap of elite fitness over a 2-D descriptor space: every pixel is coloured by the cell
// its descriptor falls in (so a grid shows squares and a CVT its Voronoi cells, outlined),
// empty cells in light grey, with axes, ticks, a title and a colour bar.
// Throws ConfigError when the descriptor is not 2-D, std::runtime_error when the file
// cannot be written.
void plot_archive(const Archive& archive, const TaskSpec& spec, const std::string& title,
                  const std::string& png_path);

}  // namespace qdfleet
