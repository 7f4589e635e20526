// planet-view: the OpenGL 4.5 core API, with prototypes linked from glvnd's
// libOpenGL (no loader: every function of GL 4.5 is exported there).
#pragma once

#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>
