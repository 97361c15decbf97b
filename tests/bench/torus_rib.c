/* torus_rib.c: writes the renderer benchmark scene of issue 6 to stdout: a
 * Catmull-Clark torus of 24 x 12 faces with a sine displacement and the
 * plastic shader, 1920x1080, PixelSamples 4 4, ShadingRate 1, gaussian 2 2.
 * Usage: torus_rib [WIDTH HEIGHT] > torus.rib */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv)
{
    int w = argc > 2 ? atoi(argv[1]) : 1920, h = argc > 2 ? atoi(argv[2]) : 1080;
    const int nu = 24, nv = 12;
    const double R = 1.0, r = 0.38, pi = 3.14159265358979323846;
    printf("##RenderMan RIB\n# benchmark: displaced Catmull-Clark torus (tests/bench/torus_rib.c)\n");
    printf("version 3.04\nDisplay \"torus.exr\" \"openexr\" \"rgba\" \"string exrpixeltype\" [\"half\"]\n");
    printf("Format %d %d 1\nPixelSamples 4 4\nPixelFilter \"gaussian\" 2 2\nShadingRate 1\n", w, h);
    printf("Projection \"perspective\" \"fov\" [30]\nTranslate 0 0 4.8\nRotate -35 1 0 0\n");
    printf("WorldBegin\n");
    printf("LightSource \"distantlight\" 1 \"intensity\" [0.9] \"from\" [-2 4 -3] \"to\" [0 0 0]\n");
    printf("LightSource \"ambientlight\" 2 \"intensity\" [0.1]\n");
    printf("Color [0.8 0.55 0.3]\nSurface \"plastic\" \"roughness\" [0.15]\n");
    printf("Attribute \"displacementbound\" \"sphere\" [0.031]\n");
    printf("Displacement \"sinedisp\" \"float amplitude\" [0.03] \"float frequency\" [1]\n");
    printf("SubdivisionMesh \"catmull-clark\" [");
    for (int k = 0; k < nu * nv; k++)
        printf("%s4", k ? " " : "");
    printf("]\n[");
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < nv; j++) {
            int i1 = (i + 1) % nu, j1 = (j + 1) % nv;
            printf("%s%d %d %d %d", i || j ? "  " : "", i * nv + j, i * nv + j1, i1 * nv + j1,
                   i1 * nv + j);
        }
    printf("]\n[] [] [] []\n\"P\" [");
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < nv; j++) {
            double a = 2 * pi * i / nu, b = 2 * pi * j / nv;
            printf("%s%.6f %.6f %.6f", i || j ? " " : "", (R + r * cos(b)) * cos(a), r * sin(b),
                   (R + r * cos(b)) * sin(a));
        }
    printf("]\nWorldEnd\n");
    return 0;
}
