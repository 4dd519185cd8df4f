#!/usr/bin/env bash
# Checks that the runtime library engines link calls no POSIX function (issue 17): the
# undefined symbols of libnimbus_runtime.a, of the libraries it links (lattice, sh; core is
# header-only) and of libnimbus_prt_runtime.a (PRT objects) must hold none of the POSIX-only
# C functions below. ISO C and C++ library
# functions are fine, and so are the pthread_* calls libstdc++'s own headers make (std::mutex,
# std::call_once): those are the standard library's, ported with it.
# With --no-exceptions (a build with -fno-exceptions -fno-rtti), it also checks that nimbus's
# code throws and catches nothing (no __cxa_throw, __cxa_begin_catch) and emits no type
# information of its own; the standard library's std::__throw_* helpers are its own business.
#   tools/check_runtime_symbols.sh BUILD_DIR [--no-exceptions]
set -euo pipefail
build=${1:?usage: tools/check_runtime_symbols.sh BUILD_DIR [--no-exceptions]}
noexcept=${2:-}
posix='open open64 openat close read write pread pwrite lseek lseek64 fsync fdatasync ftruncate
       getpid getppid kill fork vfork execl execv execve execvp waitpid wait access faccessat
       sysconf stat stat64 fstat fstat64 lstat lstat64 __xstat __fxstat __lxstat mmap mmap64 munmap
       mprotect unlink unlinkat rmdir mkdir opendir readdir readdir64 closedir realpath getcwd chdir
       isatty dup dup2 pipe poll select usleep nanosleep sleep sigaction signal raise dlopen dlsym
       posix_memalign gettimeofday clock_gettime'
status=0
for lib in runtime lattice sh prt_runtime; do
  a="$build/lib/libnimbus_${lib}.a"
  if [ ! -f "$a" ]; then echo "check_runtime_symbols: $a not found (a static build of nimbus)" >&2; exit 2; fi
  undefined=$(nm -u --format=just-symbols "$a" 2>/dev/null | sort -u)
  for f in $posix; do
    if grep -qx -e "$f" -e "${f}@.*" <<<"$undefined"; then
      echo "check_runtime_symbols: $a calls the POSIX function $f" >&2
      status=1
    fi
  done
  if [ "$noexcept" = --no-exceptions ]; then
    for f in __cxa_throw __cxa_rethrow __cxa_begin_catch __cxa_allocate_exception; do
      if grep -qx "$f" <<<"$undefined"; then
        echo "check_runtime_symbols: $a uses exceptions ($f) in a build without them" >&2
        status=1
      fi
    done
    if nm -C "$a" 2>/dev/null | grep -q " [VRDW] typeinfo for nimbus::"; then
      echo "check_runtime_symbols: $a emits type information in a build without RTTI" >&2
      status=1
    fi
  fi
done
if [ $status -eq 0 ]; then
  echo "check_runtime_symbols: libnimbus_{runtime,lattice,sh,prt_runtime}.a call no POSIX function"
  [ "$noexcept" = --no-exceptions ] && echo "check_runtime_symbols: and throw, catch and describe no type"
fi
exit $status
