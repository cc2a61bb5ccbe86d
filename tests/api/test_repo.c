/* test_repo.c — the repository stands on its own: no file it tracks points a reader at a file it does not
 * have (notes kept outside it, a sibling folder, a path since moved), and its licence is the one the
 * OpenAPI document states. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "deploy_util.h"
#include "harness.h"

/* Top-level folders of the repository: a token starting with one of these is a path to check. */
static const char *const tops[] = {"docs/",   "server/", "solver/", "include/", "schema/", "tests/",
                                   "deploy/", "core/",   "cli/",    ".ci/",     NULL};
/* Names of things outside the repository that a reader of it cannot open. */
static const char *const outside[] = {"DESIGN.md", "research/", "shared/", "../", NULL};

static int path_char(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
           c == '.' || c == '/' || c == '@' || c == '*' || c == '{' || c == '}' || c == '[' || c == ']' || c == '$' ||
           c == '<' || c == '>';
}

/* The end of the path token starting at s, less trailing punctuation ("docs/tnm.md." -> "docs/tnm.md"). */
static const char *token_end(const char *s)
{
    const char *e = s;
    while (*e && path_char(*e))
        e++;
    while (e > s && (e[-1] == '.' || e[-1] == ')' || e[-1] == ',' || e[-1] == ':'))
        e--;
    return e;
}

/* A path with a component spelled in capitals as a placeholder: tests/fuzz/corpus/NAME, schema/materials/ID.json. */
static int placeholder(const char *tok)
{
    static const char *const names[] = {"NAME", "ID", "TARGET", "FILE", "DIR", "N", "NNN", "X", NULL};
    for (const char *c = tok; c; c = strchr(c, '/')) {
        if (*c == '/') c++;
        size_t len = strcspn(c, "/.");
        for (size_t w = 0; w < len; w += strcspn(c + w, "_") + 1) { /* words of the component: fuzz_NAME */
            size_t wl = strcspn(c + w, "_/.");
            for (int i = 0; names[i]; i++)
                if (wl == strlen(names[i]) && !strncmp(c + w, names[i], wl)) return 1;
        }
    }
    return 0;
}

/* Checks one file's text; reports each dangling reference (up to a few per file) through t. Returns the
 * number found. */
static int check_text(pd_test_ctx *t, const char *root, const char *file, const char *text)
{
    int bad = 0;
    for (const char *s = text; *s; s++) {
        if (s > text && (path_char(s[-1]) && s[-1] != '.')) continue; /* only at the start of a token */
        for (int o = 0; outside[o]; o++) {
            size_t n = strlen(outside[o]);
            if (strncmp(s, outside[o], n) != 0) continue;
            const char *e = token_end(s);
            if (!strcmp(outside[o], "../")) { /* relative to the file: fine when it resolves inside */
                char rel[512], full[5200];
                const char *slash = strrchr(file, '/');
                if ((size_t)(e - s) >= sizeof rel) continue;
                memcpy(rel, s, (size_t)(e - s));
                rel[e - s] = '\0';
                const char *last = strrchr(rel, '/'), *ext = strrchr(last, '.');
                /* only documents a reader is sent to; "../x" or "../server/http.h" are test inputs */
                if (!ext || (strcmp(ext, ".md") && strcmp(ext, ".csv") && strcmp(ext, ".txt") && strcmp(ext, ".json")))
                    continue;
                snprintf(full, sizeof full, "%s/%.*s/%s", root, slash ? (int)(slash - file) : 0, file, rel);
                if (access(full, F_OK) == 0 && !strstr(rel, "shared/")) continue;
            }
            if (bad++ < 5)
                pd_test_note(t, "%s: refers to '%.*s', which is not part of this repository", file, (int)(e - s), s);
            s = e - 1;
            break;
        }
        for (int k = 0; tops[k]; k++) {
            size_t n = strlen(tops[k]);
            if (strncmp(s, tops[k], n) != 0) continue;
            const char *e = token_end(s);
            char tok[512];
            if ((size_t)(e - s) >= sizeof tok) break;
            memcpy(tok, s, (size_t)(e - s));
            tok[e - s] = '\0';
            /* a pattern, a template, a bare folder, installed packages, a placeholder (NAME, ID, TARGET) */
            if (strpbrk(tok, "*{}$<>@") || strlen(tok) == n || strstr(tok, "node_modules") || placeholder(tok)) break;
            char *br = strstr(tok, ".["); /* file.[ch]: the first of the pair */
            if (br && br[2] && br[3] && br[4] == ']') br[1] = br[2], br[2] = '\0';
            char full[4700];
            snprintf(full, sizeof full, "%s/%s", root, tok);
            if (access(full, F_OK) != 0 && bad++ < 5)
                pd_test_note(t, "%s: refers to %s, which does not exist", file, tok);
            break;
        }
    }
    return bad;
}

PD_TEST(api_repo, every_path_a_file_mentions_exists_in_the_repository)
{
    char root[4096], cmd[4200];
    pd_src_path(".", root, sizeof root);
    snprintf(cmd, sizeof cmd, "cd '%s' && git ls-files 2>/dev/null", root);
    FILE *ls = popen(cmd, "r");
    PD_EXPECT(ls != NULL, "git ls-files in %s", root);
    char name[1024];
    int files = 0, bad = 0;
    while (fgets(name, sizeof name, ls)) {
        name[strcspn(name, "\n")] = '\0';
        size_t n = strlen(name);
        /* binary files, and npm lock files (their node_modules/... keys name installed packages) */
        if ((n > 4 && !strcmp(name + n - 4, ".png")) || strstr(name, "package-lock.json")) continue;
        char full[5200];
        snprintf(full, sizeof full, "%s/%s", root, name);
        char *text = pd_read_file(full);
        if (!text) continue; /* deleted in the work tree */
        if (strlen(text) == 0 || memchr(text, '\0', strlen(text) + 1) != text + strlen(text)) {
            free(text);
            continue;
        }
        files++;
        if (strcmp(name, "tests/api/test_repo.c") != 0) bad += check_text(t, root, name, text); /* not its own lists */
        free(text);
    }
    int rc = pclose(ls);
    PD_EXPECT(rc == 0 && files > 50, "git ls-files listed %d text files (exit %d); the test needs a git checkout",
              files, rc);
    PD_EXPECT(bad == 0, "%d references to paths this repository does not have (first ones above)", bad);
}

/* The OpenAPI document's licence is the repository's LICENSE. */
PD_TEST(api_repo, license_file_matches_the_openapi_license)
{
    char p1[4096], p2[4096];
    char *lic = pd_read_file(pd_src_path("LICENSE", p1, sizeof p1));
    char *api = pd_read_file(pd_src_path("schema/openapi.json", p2, sizeof p2));
    PD_EXPECT(lic != NULL && api != NULL, "LICENSE and schema/openapi.json are readable");
    int mit = strncmp(lic, "MIT License", 11) == 0;
    int says = strstr(api, "\"license\": {\"name\": \"MIT\", \"identifier\": \"MIT\"}") != NULL;
    free(lic);
    free(api);
    PD_EXPECT(mit, "LICENSE is the MIT licence");
    PD_EXPECT(says, "schema/openapi.json info.license is {name MIT, identifier MIT}");
}
