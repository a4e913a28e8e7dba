/**
 * @file om.h
 * @brief OpenMotion umbrella header: includes every public module.
 */
#ifndef OM_H
#define OM_H
#include "om_types.h"
#include "om_math.h"
#include "om_metrics.h"
#include "om_cgo.h"
#include "om_attobs.h"
#include "om_mekf.h"
#endif
