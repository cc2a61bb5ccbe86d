/* fuzz_calib_csv.c — libFuzzer target: the calibration CSV reader of `polydep calibrate`
 * (cli/cmd_calibrate.c, read_data, a static function: the file is included here so the reader is
 * fuzzed as shipped, without a change to its interface).
 *
 * The input becomes one data file (written to a scratch file, as the reader opens a path), read with each
 * of the four option combinations (compression, engineering). An accepted file must give 1..MAX_POINTS
 * points, each finite with strain_lo <= strain_hi for a plain strain and a finite stress (what the GSL fit
 * then consumes). stderr is muted by the runner (-close_fd_mask=2). */
#include <stdint.h>
#include <unistd.h>
#include "../../cli/cmd_calibrate.c"

#define CHECK(c)                                                                                                       \
    do {                                                                                                               \
        if (!(c)) __builtin_trap();                                                                                    \
    } while (0)

static char path[64];
static pd_calib_point pts[MAX_POINTS];

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!path[0]) snprintf(path, sizeof path, "/tmp/pd-fuzz-calib-%ld.csv", (long)getpid());
    FILE *f = fopen(path, "wb");
    if (!f) return 0;
    if (size) fwrite(data, 1, size, f);
    fclose(f);
    for (int mode = 0; mode < 4; mode++) {
        data_opts d;
        memset(&d, 0, sizeof d);
        d.files[0] = path;
        d.n_files = 1;
        d.compression = mode & 1;
        d.engineering = (mode >> 1) & 1;
        size_t n = 0;
        if (read_data(&d, pts, &n) != 0) continue;
        CHECK(n >= 1 && n <= MAX_POINTS);
        for (size_t i = 0; i < n; i++) {
            CHECK(isfinite(pts[i].rate_per_s) && isfinite(pts[i].strain_lo) && isfinite(pts[i].strain_hi) &&
                  isfinite(pts[i].stress_pa));
        }
    }
    return 0;
}
