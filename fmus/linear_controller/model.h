/* LinearController unit: no state besides the declared variables. */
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
