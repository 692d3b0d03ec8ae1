/*
 * A stand-in for Windows' bcryptprimitives.dll, for tests under wine only: Rust's standard
 * library for Windows imports ProcessPrng from it (Windows 10 and later have it), and Debian's
 * wine 8 does not provide that DLL, so neither cosim.exe nor the FMU DLLs would load.
 * ProcessPrng fills a buffer with random bytes and always succeeds; here it asks advapi32's
 * RtlGenRandom (SystemFunction036), which wine does implement. It is never shipped in an FMU.
 */
#include <windows.h>
#include <ntsecapi.h>

BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length) {
    while (length > 0) {
        ULONG chunk = length > 0x10000000 ? 0x10000000 : (ULONG)length;
        if (!RtlGenRandom(data, chunk)) return FALSE;
        data += chunk;
        length -= chunk;
    }
    return TRUE;
}
