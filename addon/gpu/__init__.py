# SPDX-License-Identifier: GPL-3.0-or-later
"""GPU layer: owns shaders, targets and uniform buffers for viewport, bake and tests."""
