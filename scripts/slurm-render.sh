#!/usr/bin/env bash
# Renders a scene on a Slurm cluster (docs/farm.md): one job shoots the photon maps (pm
# methods), a job array renders sample ranges, crops or (progressive pm) photon-pass ranges of
# the frame, one task each, and a job that depends on the array merges the parts. Every job runs the same caustic binary on
# a shared file system.
#
# usage: scripts/slurm-render.sh SCENE OUT.exr [options] [-- caustic render flags...]
#   --parts N        array tasks (default 4)
#   --split samples|crops|passes  split by sample range (default), by horizontal bands of
#                    rows, or by photon-pass range (--method pm or pm-direct with --passes)
#   --passes P       photon passes of the whole render (progressive pm; no maps job: each
#                    pass shoots its own photons)
#   --spp N          samples per pixel of the whole render (default 16)
#   --method NAME    caustic render --method (default pm)
#   --width W --height H  frame size (required for --split crops; default 512 x 512)
#   --work DIR       shared folder for the maps and parts (default OUT.parts)
#   --caustic PATH   the caustic binary (default: caustic on PATH)
#   --sbatch "ARGS"  extra sbatch arguments (partition, account, time limit)
#   --maps "FLAGS"   caustic maps flags for the shooting job (photon counts; give --seed,
#                    --sampler and --max-depth there too when the render flags set them)
#   --wait           wait for the merge job to finish (sbatch --wait)
# Prints the job ids. The merged image equals the single-process render with the same flags.
set -euo pipefail

die() { echo "slurm-render: error: $*" >&2; exit 2; }
[[ $# -ge 2 ]] || die "usage: scripts/slurm-render.sh SCENE OUT.exr [options] [-- render flags]"
scene=$1 out=$2
shift 2
parts=4 split=samples spp=16 method=pm width=512 height=512 work="" caustic=caustic
extra_sbatch="" maps_flags="" wait="" passes=""
render_flags=()
while [[ $# -gt 0 ]]; do
  case $1 in
    --parts) parts=$2; shift 2 ;;
    --split) split=$2; shift 2 ;;
    --spp) spp=$2; shift 2 ;;
    --passes) passes=$2; shift 2 ;;
    --method) method=$2; shift 2 ;;
    --width) width=$2; shift 2 ;;
    --height) height=$2; shift 2 ;;
    --work) work=$2; shift 2 ;;
    --caustic) caustic=$2; shift 2 ;;
    --sbatch) extra_sbatch=$2; shift 2 ;;
    --maps) maps_flags=$2; shift 2 ;;
    --wait) wait=--wait; shift ;;
    --) shift; render_flags=("$@"); break ;;
    *) die "unknown option '$1'" ;;
  esac
done
[[ $parts =~ ^[0-9]+$ && $parts -ge 2 ]] || die "--parts: expected an integer >= 2, got '$parts'"
[[ $spp =~ ^[0-9]+$ && $spp -ge 1 ]] || die "--spp: expected a positive integer, got '$spp'"
[[ $split == samples || $split == crops || $split == passes ]] ||
  die "--split: expected samples, crops or passes"
[[ $split != samples || $spp -ge $parts ]] || die "--parts $parts exceeds --spp $spp"
if [[ -n $passes ]]; then
  [[ $passes =~ ^[0-9]+$ && $passes -ge 2 ]] || die "--passes: expected an integer >= 2, got '$passes'"
  [[ $method == pm || $method == pm-direct ]] || die "--passes: progressive pm only (--method pm or pm-direct)"
fi
[[ $split != passes || -n $passes ]] || die "--split passes needs --passes P"
[[ $split != samples || -z $passes ]] || die "--split samples: a render in passes splits by passes"
[[ $split != passes || $passes -ge $parts ]] || die "--parts $parts exceeds --passes $passes"
[[ -f $scene ]] || die "$scene: no such scene"
command -v sbatch > /dev/null || die "sbatch not found (is Slurm installed?)"
work=${work:-$out.parts}
mkdir -p "$work"
scene=$(realpath "$scene") work=$(realpath "$work")
out=$(realpath -m "$out")

q() { printf '%q ' "$@"; }
common=$(q "$caustic" render "$scene" --method "$method" --spp "$spp" --width "$width" \
  --height "$height" -q ${passes:+--passes "$passes"} "${render_flags[@]}")

deps=""
case $method${passes:+-passes} in  # progressive passes shoot their own photons
  pm | pm-direct | lightmap)
    # Shoot once; every task gathers from the same maps (--load-maps).
    shoot=$(sbatch --parsable $extra_sbatch --job-name=caustic-maps --output="$work/maps.log" \
      --wrap "$(q "$caustic" maps "$scene" --save "$work/maps.cmap" -q) $maps_flags")
    echo "maps job: $shoot"
    deps="--dependency=afterok:$shoot"
    common+=" --load-maps $(q "$work/maps.cmap")"
    ;;
esac

# Task i of N: samples [i*spp/N, (i+1)*spp/N), passes [i*P/N, (i+1)*P/N) or rows
# [i*H/N, (i+1)*H/N). A script file of its own: sbatch --wrap runs /bin/sh, which cannot read
# bash's quoting of a multi-line command.
task=$work/part.sh
cat > "$task" << EOF
#!/usr/bin/env bash
set -euo pipefail
i=\$SLURM_ARRAY_TASK_ID n=$parts
if [[ $split == samples ]]; then
  a=\$((i * $spp / n)) b=\$(((i + 1) * $spp / n)) part=(--sample-range "\$a:\$b")
elif [[ $split == passes ]]; then
  a=\$((i * ${passes:-0} / n)) b=\$(((i + 1) * ${passes:-0} / n)) part=(--pass-range "\$a:\$b")
else
  a=\$((i * $height / n)) b=\$(((i + 1) * $height / n)) part=(--crop "0,\$a,$width,\$b")
fi
exec $common "\${part[@]}" -o $(printf %q "$work")/part-\$i.exr
EOF
array=$(sbatch --parsable $extra_sbatch $deps --array=0-$((parts - 1)) --job-name=caustic-part \
  --output="$work/part-%a.log" "$task")
echo "render array: $array"
files=()
for ((i = 0; i < parts; i++)); do files+=("$work/part-$i.exr"); done
merge=$(sbatch --parsable $wait $extra_sbatch --dependency=afterok:$array --job-name=caustic-merge \
  --output="$work/merge.log" --wrap "$(q "$caustic" merge "${files[@]}" -o "$out")")
echo "merge job: $merge -> $out"
