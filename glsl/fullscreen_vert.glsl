// SPDX-License-Identifier: GPL-3.0-or-later
// One triangle that covers the whole target; the fragment stage does the work.
void main()
{
  gl_Position = vec4(pos, 0.0, 1.0);
}
