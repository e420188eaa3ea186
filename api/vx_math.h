/*
** api/vx_math.h -- 4x4 column-major matrices and vectors in float64, as OpenGL
** defines them. Shared by the API layer (matrix stacks), the reference renderer
** and the drivers, so every machine projects identically.
*/
#ifndef VX_MATH_H
#define VX_MATH_H

#include <stdbool.h>

void   vx_mat_identity(double m[16]);
void   vx_mat_mul(double out[16], const double a[16], const double b[16]); /* out = a*b; out may alias */
bool   vx_mat_invert(double out[16], const double m[16]);   /* false if singular */
void   vx_mat_translate(double m[16], double x, double y, double z);   /* m = m * T */
void   vx_mat_scale(double m[16], double x, double y, double z);
void   vx_mat_rotate(double m[16], double deg, double x, double y, double z); /* axis normalised; zero axis: no-op */
/* m = m * O (glOrtho), m = m * F (glFrustum); false, m unchanged, if degenerate
** (l == r, b == t, n == f; frustum also n <= 0 or f <= 0). */
bool   vx_mat_ortho(double m[16], double l, double r, double b, double t, double n, double f);
bool   vx_mat_frustum(double m[16], double l, double r, double b, double t, double n, double f);
void   vx_mat_apply(const double m[16], const double in[4], double out[4]);  /* out = m * in */
/* Inverse-transpose of the upper 3x3 of m (for normals), into n3 (row-major 3x3);
** false if singular. */
bool   vx_mat_normal_matrix(double n3[9], const double m[16]);

double vx_dot3(const double a[3], const double b[3]);
double vx_len3(const double a[3]);
/* Normalise in place, at any magnitude (no overflow in the squares); returns the
** length (0: left as is). */
double vx_normalize3(double a[3]);

#endif
