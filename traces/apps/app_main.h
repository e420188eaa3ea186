/*
** traces/apps/app_main.h -- the command line every sample application shares:
**   NAME [--machine M] [--set k=v]... [--frames N] [--capture FILE]
** It creates the context, runs the app's setup and frames, prints a checksum of
** each frame's image, and brackets the run with vxBeginCapture/vxEndCapture when
** --capture is given (VX_TRACE=path captures too, without the option). An app
** defines its own setup/frame/release and fills an app_def; nothing else.
*/
#ifndef TRACES_APP_MAIN_H
#define TRACES_APP_MAIN_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "api/voxelator.h"

typedef struct app_def {
    const char *name;
    int         width, height, frames;      /* drawable and default frame count */
    void       *app;
    VXenum    (*setup)(void *app);
    /* Frame n into rgba (width*height*4, may be NULL); may append to note. */
    VXenum    (*frame)(void *app, int n, int nframes, uint8_t *rgba, char *note, size_t notelen);
    void      (*release)(void *app);
    void      (*describe)(void *app);       /* optional line after setup, or NULL */
} app_def;

/* FNV-1a of the image: a compact fingerprint to compare runs by eye. */
static uint32_t app_checksum(const uint8_t *p, size_t n)
{
    uint32_t h = 2166136261u;
    for (size_t k = 0; k < n; k++)
        h = (h ^ p[k]) * 16777619u;
    return h;
}

static int app_main(int argc, char **argv, const app_def *d)
{
    const char *machine = "reference", *capture = NULL, *sets[33];
    int nsets = 0, frames = d->frames;
    for (int k = 1; k < argc; k++) {
        if (strcmp(argv[k], "--machine") == 0 && k + 1 < argc)
            machine = argv[++k];
        else if (strcmp(argv[k], "--set") == 0 && k + 1 < argc && nsets < 32)
            sets[nsets++] = argv[++k];
        else if (strcmp(argv[k], "--frames") == 0 && k + 1 < argc && atoi(argv[k + 1]) > 0)
            frames = atoi(argv[++k]);
        else if (strcmp(argv[k], "--capture") == 0 && k + 1 < argc)
            capture = argv[++k];
        else {
            fprintf(stderr, "usage: %s [--machine M] [--set k=v]... [--frames N] [--capture FILE]\n", d->name);
            return 2;
        }
    }
    sets[nsets] = NULL;
    if (capture && vxBeginCapture(capture) != VX_NO_ERROR) {
        fprintf(stderr, "%s: %s\n", d->name, vxuErrorDetail());
        return 1;
    }
    VXcontext *ctx = vxCreateContext(machine, d->width, d->height, nsets ? sets : NULL);
    if (!ctx) {
        fprintf(stderr, "%s: %s\n", d->name, vxCreateError());
        return 1;
    }
    VXenum e = d->setup(d->app);
    if (e != VX_NO_ERROR) {
        fprintf(stderr, "%s: setup: %s (%s)\n", d->name, vxErrorString(e), vxuErrorDetail());
        return 1;
    }
    if (d->describe)
        d->describe(d->app);
    size_t bytes = (size_t)d->width * (size_t)d->height * 4;
    uint8_t *rgba = malloc(bytes);
    if (!rgba) {
        fprintf(stderr, "%s: out of memory\n", d->name);
        return 1;
    }
    int rc = 0;
    for (int f = 0; f < frames; f++) {
        char note[128] = "";
        e = d->frame(d->app, f, frames, rgba, note, sizeof note);
        printf("frame %d: %08x%s%s%s\n", f, app_checksum(rgba, bytes), note, e ? " error " : "",
               e ? vxErrorString(e) : "");
        rc |= e != VX_NO_ERROR;
    }
    free(rgba);
    d->release(d->app);
    vxDestroyContext(ctx);
    if (capture && vxEndCapture() != VX_NO_ERROR) {
        fprintf(stderr, "%s: %s\n", d->name, vxuErrorDetail());
        return 1;
    }
    return rc;
}

#endif
