/* Preloaded into the processes of scripts/sanitize.sh: dlclose() keeps the
 * library mapped. Mesa unloads its driver when the display is terminated;
 * the driver's own leaks would then be reported at exit with addresses that
 * no longer belong to any library, and could not be suppressed by its name. */
int dlclose(void* handle) {
  (void)handle;
  return 0;
}
