// SPDX-License-Identifier: GPL-3.0-or-later
// Work counter of the current pixel: iterations spent inside estimators
// (root isolation, fixed points) on top of the sphere-tracing steps, so the
// benchmark can report the real cost of directional estimators.
int g_inner_steps = 0;
