/* bcryptprimitives.dll for Wine 8.0, which has none: Rust's std on Windows draws its
 * random seeds (HashMap keys) from ProcessPrng of bcryptprimitives.dll, which every
 * Windows since 10 has, so the win64 library imports it. This stand-in, for the test
 * prefix only (scripts/platforms.sh; it is never shipped), answers with RtlGenRandom
 * (advapi32's SystemFunction036), which Wine has. */
#include <windows.h>
#include <ntsecapi.h>

BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length)
{
    while (length > 0) {
        ULONG chunk = length > 0x10000000u ? 0x10000000u : (ULONG)length;
        if (!RtlGenRandom(data, chunk)) {
            return FALSE;
        }
        data += chunk;
        length -= chunk;
    }
    return TRUE;
}
