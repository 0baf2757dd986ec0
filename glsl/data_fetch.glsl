// SPDX-License-Identifier: GPL-3.0-or-later
// One texel of the scene_data texture: DATA_WIDTH texels a row, addressed
// by a flat index (addon/core/tree_data.py, and the instance tables of
// addon/core/codegen.py).
const int DATA_WIDTH = 1024;

vec4 dataFetch(int i)
{
  return texelFetch(scene_data, ivec2(i % DATA_WIDTH, i / DATA_WIDTH), 0);
}
