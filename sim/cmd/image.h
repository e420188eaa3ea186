/*
** sim/cmd/image.h -- writing rendered images. PNG (libpng) now; EXR (OpenEXRCore)
** is planned behind the same call, chosen by the file's extension.
*/
#ifndef SIM_IMAGE_H
#define SIM_IMAGE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* rgba: w*h*4 bytes, rows bottom to top (as vxReadPixels returns them); the file
** is written top row first, as RGB (alpha is not displayed). False with a reason in err. */
bool vxs_image_write(const char *path, int w, int h, const uint8_t *rgba, char *err, size_t errlen);
/* Image error measures over the RGB(A) channels of two 8-bit images. */
typedef struct vxs_image_diff { int max_abs; double rmse, psnr_db; } vxs_image_diff;
vxs_image_diff vxs_image_compare(const uint8_t *a, const uint8_t *b, size_t npixels, int channels);

#endif
