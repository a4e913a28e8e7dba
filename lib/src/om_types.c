/* om_types.c - status strings. */
#include "openmotion/om_types.h"

const char *om_status_str(om_status st)
{
    switch (st) {
    case OM_OK: return "ok";
    case OM_PARTIAL: return "partial (a reading was rejected)";
    case OM_E_ARG: return "invalid argument";
    case OM_E_INPUT: return "sample rejected";
    case OM_E_NUMERIC: return "numerical failure";
    case OM_E_STATE: return "invalid state";
    case OM_E_RANGE: return "out of range";
    case OM_E_FRAME: return "malformed frame";
    case OM_E_DEGENERATE: return "degenerate geometry";
    case OM_E_NODATA: return "not enough data";
    case OM_E_IO: return "I/O error";
    }
    return "unknown status";
}
