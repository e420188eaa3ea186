/*
** api/vx_math.c -- 4x4 column-major matrices in float64, exactly as OpenGL 1.x
** defines glTranslate, glRotate, glScale, glOrtho and glFrustum. Element (row r,
** column c) is m[c*4 + r].
*/
#include <math.h>
#include <string.h>
#include "api/vx_math.h"

/* M_PI is not in strict C11. */
static const double vx_pi = 3.14159265358979323846;

void vx_mat_identity(double m[16])
{
    memset(m, 0, 16 * sizeof m[0]);
    m[0] = m[5] = m[10] = m[15] = 1.0;
}

void vx_mat_mul(double out[16], const double a[16], const double b[16])
{
    double t[16];
    for (int c = 0; c < 4; c++)
        for (int r = 0; r < 4; r++) {
            double s = 0.0;
            for (int k = 0; k < 4; k++)
                s += a[k * 4 + r] * b[c * 4 + k];
            t[c * 4 + r] = s;
        }
    memcpy(out, t, sizeof t);
}

/* Cofactor expansion (as MESA's gluInvertMatrix): exact enough in float64 and
** branch-free apart from the singularity test. */
bool vx_mat_invert(double out[16], const double m[16])
{
    double inv[16];
    inv[0]  =  m[5]*m[10]*m[15] - m[5]*m[11]*m[14] - m[9]*m[6]*m[15]
             + m[9]*m[7]*m[14] + m[13]*m[6]*m[11] - m[13]*m[7]*m[10];
    inv[4]  = -m[4]*m[10]*m[15] + m[4]*m[11]*m[14] + m[8]*m[6]*m[15]
             - m[8]*m[7]*m[14] - m[12]*m[6]*m[11] + m[12]*m[7]*m[10];
    inv[8]  =  m[4]*m[9]*m[15] - m[4]*m[11]*m[13] - m[8]*m[5]*m[15]
             + m[8]*m[7]*m[13] + m[12]*m[5]*m[11] - m[12]*m[7]*m[9];
    inv[12] = -m[4]*m[9]*m[14] + m[4]*m[10]*m[13] + m[8]*m[5]*m[14]
             - m[8]*m[6]*m[13] - m[12]*m[5]*m[10] + m[12]*m[6]*m[9];
    inv[1]  = -m[1]*m[10]*m[15] + m[1]*m[11]*m[14] + m[9]*m[2]*m[15]
             - m[9]*m[3]*m[14] - m[13]*m[2]*m[11] + m[13]*m[3]*m[10];
    inv[5]  =  m[0]*m[10]*m[15] - m[0]*m[11]*m[14] - m[8]*m[2]*m[15]
             + m[8]*m[3]*m[14] + m[12]*m[2]*m[11] - m[12]*m[3]*m[10];
    inv[9]  = -m[0]*m[9]*m[15] + m[0]*m[11]*m[13] + m[8]*m[1]*m[15]
             - m[8]*m[3]*m[13] - m[12]*m[1]*m[11] + m[12]*m[3]*m[9];
    inv[13] =  m[0]*m[9]*m[14] - m[0]*m[10]*m[13] - m[8]*m[1]*m[14]
             + m[8]*m[2]*m[13] + m[12]*m[1]*m[10] - m[12]*m[2]*m[9];
    inv[2]  =  m[1]*m[6]*m[15] - m[1]*m[7]*m[14] - m[5]*m[2]*m[15]
             + m[5]*m[3]*m[14] + m[13]*m[2]*m[7] - m[13]*m[3]*m[6];
    inv[6]  = -m[0]*m[6]*m[15] + m[0]*m[7]*m[14] + m[4]*m[2]*m[15]
             - m[4]*m[3]*m[14] - m[12]*m[2]*m[7] + m[12]*m[3]*m[6];
    inv[10] =  m[0]*m[5]*m[15] - m[0]*m[7]*m[13] - m[4]*m[1]*m[15]
             + m[4]*m[3]*m[13] + m[12]*m[1]*m[7] - m[12]*m[3]*m[5];
    inv[14] = -m[0]*m[5]*m[14] + m[0]*m[6]*m[13] + m[4]*m[1]*m[14]
             - m[4]*m[2]*m[13] - m[12]*m[1]*m[6] + m[12]*m[2]*m[5];
    inv[3]  = -m[1]*m[6]*m[11] + m[1]*m[7]*m[10] + m[5]*m[2]*m[11]
             - m[5]*m[3]*m[10] - m[9]*m[2]*m[7] + m[9]*m[3]*m[6];
    inv[7]  =  m[0]*m[6]*m[11] - m[0]*m[7]*m[10] - m[4]*m[2]*m[11]
             + m[4]*m[3]*m[10] + m[8]*m[2]*m[7] - m[8]*m[3]*m[6];
    inv[11] = -m[0]*m[5]*m[11] + m[0]*m[7]*m[9] + m[4]*m[1]*m[11]
             - m[4]*m[3]*m[9] - m[8]*m[1]*m[7] + m[8]*m[3]*m[5];
    inv[15] =  m[0]*m[5]*m[10] - m[0]*m[6]*m[9] - m[4]*m[1]*m[10]
             + m[4]*m[2]*m[9] + m[8]*m[1]*m[6] - m[8]*m[2]*m[5];
    double det = m[0] * inv[0] + m[1] * inv[4] + m[2] * inv[8] + m[3] * inv[12];
    if (det == 0.0 || !isfinite(det))
        return false;
    double r = 1.0 / det;
    for (int i = 0; i < 16; i++) {
        inv[i] *= r;
        if (!isfinite(inv[i]))
            return false;
    }
    memcpy(out, inv, sizeof inv);
    return true;
}

void vx_mat_translate(double m[16], double x, double y, double z)
{
    for (int r = 0; r < 4; r++)
        m[12 + r] += m[r] * x + m[4 + r] * y + m[8 + r] * z;
}

void vx_mat_scale(double m[16], double x, double y, double z)
{
    for (int r = 0; r < 4; r++) {
        m[r] *= x;
        m[4 + r] *= y;
        m[8 + r] *= z;
    }
}

void vx_mat_rotate(double m[16], double deg, double x, double y, double z)
{
    double len = sqrt(x * x + y * y + z * z);
    if (len == 0.0 || !isfinite(len))
        return;
    x /= len; y /= len; z /= len;
    double a = deg * (vx_pi / 180.0);
    double c = cos(a), s = sin(a), t = 1.0 - c;
    double R[16] = {
        x * x * t + c,     y * x * t + z * s, x * z * t - y * s, 0,
        x * y * t - z * s, y * y * t + c,     y * z * t + x * s, 0,
        x * z * t + y * s, y * z * t - x * s, z * z * t + c,     0,
        0, 0, 0, 1
    };
    vx_mat_mul(m, m, R);
}

bool vx_mat_ortho(double m[16], double l, double r, double b, double t, double n, double f)
{
    if (l == r || b == t || n == f)
        return false;
    double O[16] = {
        2.0 / (r - l), 0, 0, 0,
        0, 2.0 / (t - b), 0, 0,
        0, 0, -2.0 / (f - n), 0,
        -(r + l) / (r - l), -(t + b) / (t - b), -(f + n) / (f - n), 1
    };
    vx_mat_mul(m, m, O);
    return true;
}

bool vx_mat_frustum(double m[16], double l, double r, double b, double t, double n, double f)
{
    if (n <= 0.0 || f <= 0.0 || l == r || b == t || n == f)
        return false;
    double F[16] = {
        2.0 * n / (r - l), 0, 0, 0,
        0, 2.0 * n / (t - b), 0, 0,
        (r + l) / (r - l), (t + b) / (t - b), -(f + n) / (f - n), -1,
        0, 0, -2.0 * f * n / (f - n), 0
    };
    vx_mat_mul(m, m, F);
    return true;
}

void vx_mat_apply(const double m[16], const double in[4], double out[4])
{
    double t[4];
    for (int r = 0; r < 4; r++)
        t[r] = m[r] * in[0] + m[4 + r] * in[1] + m[8 + r] * in[2] + m[12 + r] * in[3];
    memcpy(out, t, sizeof t);
}

/* The inverse-transpose of A equals cofactor(A) / det(A). */
bool vx_mat_normal_matrix(double n3[9], const double m[16])
{
    double a[3][3];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            a[r][c] = m[c * 4 + r];
    double C[3][3];
    C[0][0] = a[1][1] * a[2][2] - a[1][2] * a[2][1];
    C[0][1] = a[1][2] * a[2][0] - a[1][0] * a[2][2];
    C[0][2] = a[1][0] * a[2][1] - a[1][1] * a[2][0];
    C[1][0] = a[0][2] * a[2][1] - a[0][1] * a[2][2];
    C[1][1] = a[0][0] * a[2][2] - a[0][2] * a[2][0];
    C[1][2] = a[0][1] * a[2][0] - a[0][0] * a[2][1];
    C[2][0] = a[0][1] * a[1][2] - a[0][2] * a[1][1];
    C[2][1] = a[0][2] * a[1][0] - a[0][0] * a[1][2];
    C[2][2] = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    double det = a[0][0] * C[0][0] + a[0][1] * C[0][1] + a[0][2] * C[0][2];
    if (det == 0.0 || !isfinite(det))
        return false;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            n3[r * 3 + c] = C[r][c] / det;
    return true;
}

double vx_dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

double vx_len3(const double a[3])
{
    return sqrt(vx_dot3(a, a));
}

/* Where the squares would overflow (|a| beyond 2^511: a normal through a modelview
** scaled by 1e-300 is 1e300 long) or lose their bits to underflow, the vector is
** first scaled by a power of two (exact), so the direction is right at any
** magnitude; elsewhere the plain form, bit for bit as before. The length returned
** is then |a| computed without overflow (+Inf only beyond DBL_MAX). */
double vx_normalize3(double a[3])
{
    double l = vx_len3(a);
    if (l > 0x1p-450 && l < 0x1p450) {
        a[0] /= l; a[1] /= l; a[2] /= l;
        return l;
    }
    double m = fmax(fabs(a[0]), fmax(fabs(a[1]), fabs(a[2])));
    if (!(m > 0.0) || !isfinite(m))
        return m > 0.0 ? m : 0.0;
    int e;
    frexp(m, &e);
    double b[3] = { ldexp(a[0], -e), ldexp(a[1], -e), ldexp(a[2], -e) };
    double lb = vx_len3(b);            /* in [0.5, 1.74] */
    a[0] = b[0] / lb; a[1] = b[1] / lb; a[2] = b[2] / lb;
    return ldexp(lb, e);
}
