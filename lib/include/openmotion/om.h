/**
 * @file om.h
 * @brief OpenMotion umbrella header: includes every public module.
 */
#ifndef OM_H
#define OM_H
#include "om_types.h"
#include "om_math.h"
#include "om_acccal.h"
#include "om_attobs.h"
#include "om_calib.h"
#include "om_calib_q31.h"
#include "om_cgo.h"
#include "om_cgo_q31.h"
#include "om_fix.h"
#include "om_gyrocal.h"
#include "om_magcal.h"
#include "om_maglag.h"
#include "om_magonline.h"
#include "om_mekf.h"
#include "om_metrics.h"
#include "om_pf.h"
#include "om_quest.h"
#include "om_request.h"
#include "om_rest.h"
#include "om_rng.h"
#include "om_usque.h"
#endif
