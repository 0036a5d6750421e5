# Run at every build (cmake -P): writes OUT, the git commit and dirty flag of SOURCE_DIR as C++,
# only when they changed, so an unchanged tree rebuilds nothing and a new commit or an edit is
# in the next binary without re-running cmake.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${SOURCE_DIR}
  OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE commit_failed)
if(commit_failed OR NOT commit)
  set(commit "unknown")
  set(dirty "true")  # no git: nothing proves the sources are a commit's
else()
  # Tracked files that differ from the commit (untracked files are not built).
  execute_process(COMMAND git --no-optional-locks status --porcelain --untracked-files=no WORKING_DIRECTORY ${SOURCE_DIR}
    OUTPUT_VARIABLE changes OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(changes)
    set(dirty "true")
  else()
    set(dirty "false")
  endif()
endif()
set(text "// Generated at build time by cmake/git_provenance.cmake; do not edit.
namespace jamflow::detail {
extern const char* const k_git_commit = \"${commit}\";
extern const bool k_git_dirty = ${dirty};
}  // namespace jamflow::detail
")
if(EXISTS ${OUT})
  file(READ ${OUT} old)
endif()
if(NOT "${old}" STREQUAL "${text}")
  file(WRITE ${OUT} "${text}")
endif()
