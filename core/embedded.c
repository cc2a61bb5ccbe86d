/* embedded.c — lookup in the generated table of embedded files. */
#include <string.h>
#include "embedded.h"

const pd_embedded_file *pd_embedded_find(const char *path)
{
    for (const pd_embedded_file *f = pd_embedded_files; f->path; f++)
        if (strcmp(f->path, path) == 0) return f;
    return NULL;
}
