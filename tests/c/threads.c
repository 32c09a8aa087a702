/* libsmarpod.so.1 from several threads, loaded by name with dlopen (LD_LIBRARY_PATH).
 *
 * One thread moves with waitForCompletion (a slow move); one polls GetPose and GetMoveStatus
 * all along and prints what it reads; one stops the move once it reads MOVING. Every loop is
 * bounded. Prints lines the test reads:
 *   reach X Y Z RX RY RZ REACHABLE      IsPoseReachable of poses given on the command line
 *   poll STATUS X Y Z RX RY RZ          what the poller read
 *   move STATUS                         what the blocking Move returned (514: stopped)
 *   final STATUS X Y Z RX RY RZ
 * Usage: threads LOCATOR TX TY TZ TRX TRY TRZ [X Y Z RX RY RZ]...
 */
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>
#include "SmarPod.h"

typedef Smarpod_Status (*fn_open)(unsigned int *, unsigned int, const char *, const char *);
typedef Smarpod_Status (*fn_id)(unsigned int);
typedef Smarpod_Status (*fn_pose)(unsigned int, Smarpod_Pose *);
typedef Smarpod_Status (*fn_cpose_int)(unsigned int, const Smarpod_Pose *, int *);
typedef Smarpod_Status (*fn_uintp)(unsigned int, unsigned int *);
typedef Smarpod_Status (*fn_move)(unsigned int, const Smarpod_Pose *, unsigned int, int);
typedef Smarpod_Status (*fn_speed)(unsigned int, int, double);

static fn_open p_open;
static fn_id p_close, p_ref, p_stop;
static fn_pose p_getpose;
static fn_cpose_int p_reachable;
static fn_uintp p_status;
static fn_move p_move;
static fn_speed p_speed;

static unsigned int id;
static Smarpod_Pose target;
static volatile int moving_seen = 0, move_done = 0;
static Smarpod_Status move_status = 999;
static pthread_mutex_t out = PTHREAD_MUTEX_INITIALIZER;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

static void *mover(void *arg)
{
    (void)arg;
    move_status = p_move(id, &target, 0, SMARPOD_TRUE);
    move_done = 1;
    return NULL;
}

static void *poller(void *arg)
{
    double t0 = now();
    (void)arg;
    while (!move_done && now() - t0 < 20.0) {  /* bounded: 20 s */
        unsigned int st = 99;
        Smarpod_Pose p;
        Smarpod_Status a = p_status(id, &st), b = p_getpose(id, &p);
        if (a != SMARPOD_OK || b != SMARPOD_OK) {
            printf("error poll %u %u\n", a, b);
            return NULL;
        }
        if (st == SMARPOD_MOVING)
            moving_seen = 1;
        pthread_mutex_lock(&out);
        printf("poll %u %.17g %.17g %.17g %.17g %.17g %.17g\n", st, p.positionX, p.positionY,
               p.positionZ, p.rotationX, p.rotationY, p.rotationZ);
        pthread_mutex_unlock(&out);
        usleep(2000);
    }
    return NULL;
}

static void *stopper(void *arg)
{
    double t0 = now();
    (void)arg;
    while (!moving_seen && now() - t0 < 20.0)
        usleep(1000);
    usleep(100000);  /* let the move run 0.1 s */
    printf("stop %u\n", p_stop(id));
    return NULL;
}

#define LOAD(var, type, name) \
    if ((var = (type)dlsym(lib, name)) == NULL) { printf("error dlsym %s\n", name); return 2; }

int main(int argc, char **argv)
{
    void *lib;
    pthread_t t[3];
    unsigned int st;
    Smarpod_Pose p;
    int k;
    if (argc < 8 || (argc - 8) % 6 != 0) {
        fprintf(stderr, "usage: threads LOCATOR TX TY TZ TRX TRY TRZ [X Y Z RX RY RZ]...\n");
        return 2;
    }
    lib = dlopen("libsmarpod.so.1", RTLD_NOW);
    if (lib == NULL) {
        printf("error dlopen %s\n", dlerror());
        return 2;
    }
    LOAD(p_open, fn_open, "Smarpod_Open") LOAD(p_close, fn_id, "Smarpod_Close")
    LOAD(p_ref, fn_id, "Smarpod_FindReferenceMarks") LOAD(p_stop, fn_id, "Smarpod_Stop")
    LOAD(p_getpose, fn_pose, "Smarpod_GetPose") LOAD(p_reachable, fn_cpose_int, "Smarpod_IsPoseReachable")
    LOAD(p_status, fn_uintp, "Smarpod_GetMoveStatus") LOAD(p_move, fn_move, "Smarpod_Move")
    LOAD(p_speed, fn_speed, "Smarpod_SetSpeed")
    if (p_open(&id, 10001, argv[1], "") != SMARPOD_OK || p_ref(id) != SMARPOD_OK
            || p_speed(id, SMARPOD_TRUE, 1e-4) != SMARPOD_OK) {  /* 0.1 mm/s: a slow move */
        printf("error setup\n");
        return 2;
    }
    target = (Smarpod_Pose){atof(argv[2]), atof(argv[3]), atof(argv[4]), atof(argv[5]), atof(argv[6]),
                            atof(argv[7])};
    for (k = 8; k + 5 < argc; k += 6) {
        Smarpod_Pose q = {atof(argv[k]), atof(argv[k + 1]), atof(argv[k + 2]), atof(argv[k + 3]),
                          atof(argv[k + 4]), atof(argv[k + 5])};
        int r = -1;
        Smarpod_Status s = p_reachable(id, &q, &r);
        printf("reach %.17g %.17g %.17g %.17g %.17g %.17g %d %u\n", q.positionX, q.positionY, q.positionZ,
               q.rotationX, q.rotationY, q.rotationZ, r, s);
    }
    pthread_create(&t[0], NULL, mover, NULL);
    pthread_create(&t[1], NULL, poller, NULL);
    pthread_create(&t[2], NULL, stopper, NULL);
    for (k = 0; k < 3; k++)
        pthread_join(t[k], NULL);
    printf("move %u\n", move_status);
    if (p_status(id, &st) != SMARPOD_OK || p_getpose(id, &p) != SMARPOD_OK) {
        printf("error final\n");
        return 2;
    }
    printf("final %u %.17g %.17g %.17g %.17g %.17g %.17g\n", st, p.positionX, p.positionY, p.positionZ,
           p.rotationX, p.rotationY, p.rotationZ);
    return p_close(id) == SMARPOD_OK ? 0 : 2;
}
