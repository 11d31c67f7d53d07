/* The host's resource location, made into one pythonfmu 0.7.0 reads: see resource_uri.c. */
#ifndef TAILSITTER_RESOURCE_URI_H
#define TAILSITTER_RESOURCE_URI_H

/* "file://<decoded absolute path>" (malloc'ed; free it) if the model's slavemodule.txt is readable there;
   else NULL, and *why says what is wrong with the location. */
char *pythonfmu_resource_uri(const char *uri, const char **why);

#endif
