/*
 * The resource location a host passes to fmi2Instantiate, made into one pythonfmu 0.7.0 can read (status shim).
 *
 * pythonfmu turns the URI into a path by replacing each "%20" with a space and deleting the first "file://"
 * (fmi2.cpp), then reads <path>/slavemodule.txt; when it cannot, it calls a NULL class and the host
 * segfaults. So a URI of RFC 3986 with any other escape (a folder named "run (2)" or "é": %28, %C3%A9, as
 * Python's Path.as_uri and fmpy write them) or of the form "file:/path" or "file://localhost/path" crashed
 * the host. Here the URI is decoded, the model's slavemodule.txt is checked, and pythonfmu gets
 * "file://" and the plain path.
 */
#define _GNU_SOURCE
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "resource_uri.h"

static int hex(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* The local path of a file URI (file:///p, file://localhost/p, file:/p), percent-decoded, or a bare absolute
   path as it is; NULL (and *why) otherwise. The result is malloc'ed with room for "file://" in front. */
static char *local_path(const char *uri, const char **why) {
    static const char SCHEME[] = "file://";
    const char *p = uri;
    char *out, *o;
    int decode = strncmp(uri, "file:", 5) == 0;
    if (decode) {
        p = uri + 5;
        if (strncmp(p, "//", 2) == 0) {
            p += 2;
            if (strncmp(p, "localhost/", 10) == 0) p += 9;
        }
    }
    if (*p != '/') {
        *why = "it is not a file URI of an absolute local path (file:///...)";
        return NULL;
    }
    out = (char *)malloc(sizeof SCHEME + strlen(p)); /* a decoded path is never longer */
    if (!out) {
        *why = "out of memory";
        return NULL;
    }
    o = out + sizeof SCHEME - 1;
    for (; *p; p++) {
        if (decode && p[0] == '%' && hex(p[1]) >= 0 && hex(p[2]) >= 0) {
            *o = (char)(hex(p[1]) * 16 + hex(p[2]));
            if (*o == '\0') {
                free(out);
                *why = "it encodes a NUL byte";
                return NULL;
            }
            o++;
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    *o = '\0';
    memcpy(out, SCHEME, sizeof SCHEME - 1);
    return out;
}

char *pythonfmu_resource_uri(const char *uri, const char **why) {
    static const char LIST[] = "/slavemodule.txt";
    char *location = local_path(uri ? uri : "", why), *listing;
    const char *path;
    int readable;
    if (!location) return NULL;
    path = location + strlen("file://");
    if (strstr(path, "%20")) { /* pythonfmu would make it a space */
        free(location);
        *why = "its path contains \"%20\", which pythonfmu 0.7.0 reads as a space";
        return NULL;
    }
    listing = (char *)malloc(strlen(path) + sizeof LIST);
    if (!listing) {
        free(location);
        *why = "out of memory";
        return NULL;
    }
    memcpy(listing, path, strlen(path));
    memcpy(listing + strlen(path), LIST, sizeof LIST);
    readable = access(listing, R_OK) == 0;
    free(listing);
    if (!readable) {
        free(location);
        *why = "there is no readable slavemodule.txt there (the unzipped FMU's resources folder has one)";
        return NULL;
    }
    return location;
}
