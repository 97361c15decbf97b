/* mathx.c: the matrix helpers too long to inline. */
#include "mathx.h"

int ry_mat_invert(const ry_mat4 *m, ry_mat4 *out)
{
    /* Gauss-Jordan with partial pivoting in double precision. */
    double a[4][8];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            a[i][j] = m->m[i][j];
            a[i][j + 4] = (i == j);
        }
    for (int c = 0; c < 4; c++) {
        int p = c;
        for (int r = c + 1; r < 4; r++)
            if (fabs(a[r][c]) > fabs(a[p][c]))
                p = r;
        if (fabs(a[p][c]) < 1e-300)
            return -1;
        if (p != c)
            for (int j = 0; j < 8; j++) {
                double t = a[c][j];
                a[c][j] = a[p][j];
                a[p][j] = t;
            }
        double d = a[c][c];
        for (int j = 0; j < 8; j++)
            a[c][j] /= d;
        for (int r = 0; r < 4; r++) {
            if (r == c)
                continue;
            double f = a[r][c];
            if (f != 0)
                for (int j = 0; j < 8; j++)
                    a[r][j] -= f * a[c][j];
        }
    }
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            out->m[i][j] = (float)a[i][j + 4];
    return 0;
}

ry_mat4 ry_mat_translate(float x, float y, float z)
{
    ry_mat4 r = ry_mat_identity();
    r.m[3][0] = x;
    r.m[3][1] = y;
    r.m[3][2] = z;
    return r;
}

ry_mat4 ry_mat_scale(float x, float y, float z)
{
    ry_mat4 r = ry_mat_identity();
    r.m[0][0] = x;
    r.m[1][1] = y;
    r.m[2][2] = z;
    return r;
}

/* RenderMan's Rotate: right-handed about the axis in a left-handed space,
 * which in the row-vector convention is the standard axis-angle matrix. */
ry_mat4 ry_mat_rotate(float degrees, float ax, float ay, float az)
{
    double l = sqrt((double)ax * ax + (double)ay * ay + (double)az * az);
    ry_mat4 r = ry_mat_identity();
    if (l == 0)
        return r;
    double x = ax / l, y = ay / l, z = az / l;
    double a = degrees * M_PI / 180.0, c = cos(a), s = sin(a), t = 1 - c;
    r.m[0][0] = (float)(t * x * x + c);
    r.m[0][1] = (float)(t * x * y + s * z);
    r.m[0][2] = (float)(t * x * z - s * y);
    r.m[1][0] = (float)(t * x * y - s * z);
    r.m[1][1] = (float)(t * y * y + c);
    r.m[1][2] = (float)(t * y * z + s * x);
    r.m[2][0] = (float)(t * x * z + s * y);
    r.m[2][1] = (float)(t * y * z - s * x);
    r.m[2][2] = (float)(t * z * z + c);
    return r;
}
