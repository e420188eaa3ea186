/*
** tests/test_doc_links.c -- the documents point only inside the repository: every
** relative Markdown link of README.md and of the .md files in docs/ names a file that exists under
** the repository root, and no document refers to a document by an absolute path
** (such a reference works only on the machine it was written on).
** Run from the repository root.
*/
#define _XOPEN_SOURCE 700           /* realpath */
#include <dirent.h>
#include <limits.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

static char g_root[PATH_MAX];
static int g_links, g_bad;

static void check_target(const char *doc, int line, const char *t, size_t n)
{
    char target[PATH_MAX], path[2 * PATH_MAX], real[PATH_MAX];
    if (n == 0 || n >= sizeof target)
        return;
    memcpy(target, t, n);
    target[n] = '\0';
    if (strstr(target, "://") || strncmp(target, "mailto:", 7) == 0 || target[0] == '#')
        return;
    char *hash = strchr(target, '#');
    if (hash)
        *hash = '\0';
    g_links++;
    const char *slash = strrchr(doc, '/');
    if (target[0] == '/')
        snprintf(path, sizeof path, "%s", target);
    else
        snprintf(path, sizeof path, "%.*s%s", slash ? (int)(slash - doc + 1) : 0, doc, target);
    bool inside = realpath(path, real) && strncmp(real, g_root, strlen(g_root)) == 0 &&
                  (real[strlen(g_root)] == '/' || real[strlen(g_root)] == '\0');
    if (!inside) {
        printf("%s:%d: link to %s: not a file of the repository\n", doc, line, target);
        g_bad++;
    }
}

static void check_doc(const char *doc)
{
    FILE *f = fopen(doc, "r");
    assert_non_null(f);
    char buf[4096];
    int line = 0;
    while (fgets(buf, sizeof buf, f)) {
        line++;
        for (const char *p = buf; (p = strstr(p, "](")) != NULL; p += 2) {
            const char *e = strchr(p + 2, ')');
            if (e)
                check_target(doc, line, p + 2, (size_t)(e - p - 2));
        }
        /* `...` spans naming a document by an absolute path */
        for (const char *p = buf; (p = strchr(p, '`')) != NULL;) {
            const char *e = strchr(p + 1, '`');
            if (!e)
                break;
            size_t n = (size_t)(e - p - 1);
            bool md = false;
            for (size_t i = 0; i + 3 <= n; i++)
                md = md || memcmp(p + 1 + i, ".md", 3) == 0;
            if (n > 3 && p[1] == '/' && md) {
                printf("%s:%d: %.*s: a document named by an absolute path\n", doc, line, (int)n, p + 1);
                g_bad++;
            }
            p = e + 1;
        }
    }
    fclose(f);
}

static void test_links_inside(void **st)
{
    (void)st;
    assert_non_null(realpath(".", g_root));
    check_doc("README.md");
    DIR *d = opendir("docs");
    assert_non_null(d);
    struct dirent *de;
    int ndocs = 1;
    while ((de = readdir(d)) != NULL) {
        size_t n = strlen(de->d_name);
        if (n > 3 && strcmp(de->d_name + n - 3, ".md") == 0) {
            char p[512];
            snprintf(p, sizeof p, "docs/%s", de->d_name);
            check_doc(p);
            ndocs++;
        }
    }
    closedir(d);
    printf("%d documents, %d relative links checked, %d outside the repository\n", ndocs, g_links, g_bad);
    assert_true(ndocs > 10 && g_links > 0);
    assert_int_equal(g_bad, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_links_inside),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
