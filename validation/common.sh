# Sourced by the validation shell scripts. require_shared_data NAME: sets $data to the shared
# meshes (SPHERESHAPE_DATA, default ../shared/data beside the repository root $root), or exits 2
# with NAME's message when they are missing.
require_shared_data() {
  data=${SPHERESHAPE_DATA:-$root/../shared/data}
  if [ ! -f "$data/MANIFEST.md" ]; then
    echo "$1: $data/MANIFEST.md not found (the shared meshes are required)" >&2
    exit 2
  fi
}
