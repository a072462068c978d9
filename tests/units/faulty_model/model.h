/* FaultyUnit (tests only): no state besides the declared variables and the glue's step counter. */
#ifndef HOMEO_MODEL_H
#define HOMEO_MODEL_H

#include "config.h"

typedef struct {
    int unused;
} ModelState;

typedef struct {
    int unused;
} ModelScratch;

#endif
