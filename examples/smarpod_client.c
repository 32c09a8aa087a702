/* A small SmarPod client in C: open, reference, check a pose, move to it, read the pose back.
 *
 * Written against the vendor's header SmarPod.h; it runs unchanged on the real controller's
 * libsmarpod.so.1 and on smarpod-pin's (smarpod-pin virtual-lib builds it and writes a
 * SmarPod.h beside it):
 *
 *   DIR="$(smarpod-pin virtual-lib | tail -n 1)"
 *   cc -I"$DIR" smarpod_client.c -o smarpod_client -L"$DIR" -lsmarpod
 *   LD_LIBRARY_PATH="$DIR" ./smarpod_client sim:
 */
#include <stdio.h>
#include "SmarPod.h"

/* Print the failing call and its status text; true if the call failed. */
static int failed(const char *what, Smarpod_Status status)
{
    const char *info = "";
    if (status == SMARPOD_OK)
        return 0;
    Smarpod_GetStatusInfo(status, &info);
    fprintf(stderr, "%s: error %u (%s)\n", what, status, info);
    return 1;
}

int main(int argc, char **argv)
{
    const char *locator = argc > 1 ? argv[1] : "sim:";
    unsigned int major, minor, update, id, status;
    int reachable = 0;
    Smarpod_Pose target = {1e-3, 0.0, -0.5e-3, 0.0, 0.0, 5.0};  /* m, m, m, deg, deg, deg */
    Smarpod_Pose pose;

    if (failed("GetDLLVersion", Smarpod_GetDLLVersion(&major, &minor, &update)))
        return 1;
    printf("library %u.%u.%u\n", major, minor, update);
    if (failed("Open", Smarpod_Open(&id, 10001, locator, "")))
        return 1;
    if (failed("FindReferenceMarks", Smarpod_FindReferenceMarks(id))  /* 5 s on the model's clock */
            || failed("SetSpeed", Smarpod_SetSpeed(id, SMARPOD_TRUE, 2e-3))  /* 2 mm/s */
            || failed("IsPoseReachable", Smarpod_IsPoseReachable(id, &target, &reachable))) {
        Smarpod_Close(id);
        return 1;
    }
    printf("reachable %d\n", reachable);
    if (reachable && (failed("Move", Smarpod_Move(id, &target, 0, SMARPOD_TRUE))
                      || failed("GetPose", Smarpod_GetPose(id, &pose))
                      || failed("GetMoveStatus", Smarpod_GetMoveStatus(id, &status)))) {
        Smarpod_Close(id);
        return 1;
    }
    if (reachable)
        printf("pose %.6f %.6f %.6f mm, %.6f %.6f %.6f deg, status %u\n", pose.positionX * 1e3,
               pose.positionY * 1e3, pose.positionZ * 1e3, pose.rotationX, pose.rotationY,
               pose.rotationZ, status);
    return failed("Close", Smarpod_Close(id));
}
