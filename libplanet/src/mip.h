// libplanet (private): the box filter that makes a parent tile's interior
// from its four children's (the pyramid's mip levels).
#pragma once

namespace planet::detail {

/// Box-filters the n x n interior `child` 2 x 2 into the n/2 x n/2 quarter
/// of the n x n interior `parent` at (ox, oy): each parent pixel the mean of
/// the valid ones of its four children (NaN: none valid), colour weighted by
/// alpha where the last channel is alpha (`alpha`). `channels` interleaved
/// floats per pixel, rows top down. Deterministic: the same sums in the same
/// order on every machine.
void MipQuarter(const float* child, float* parent, int n, int channels, bool alpha, int ox,
                int oy);

}  // namespace planet::detail
