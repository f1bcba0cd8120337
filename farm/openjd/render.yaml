# Render frames of an Analytic Bump scene on a render farm, one task per chunk of frames.
# Open Job Description (the job format AWS Deadline Cloud runs); see docs/farm.md.
#
#   openjd check farm/openjd/render.yaml
#   openjd run farm/openjd/render.yaml --step Render -tp Frame=2 -p OutDir=out/frames \
#       -p Blender=python -p Config=shot.json          # one task: frame 2 of render.py's own scene
#   openjd run farm/openjd/render.yaml --step Render -p Frames=1-24 -p ChunkSize=8 \
#       -p BlendFile=shot.blend -p OutDir=out/frames   # every task: a saved .blend, 8 frames a task
#
# The scene is either scripts/render.py's own (its flags as a --config JSON, or none: the plain
# teapot) or a saved .blend (render.py --blend: its own scene, camera and settings; a worker
# needs no add-on for it).  Each task runs
#   <Blender> <ProjectDir>/scripts/render.py -- --out <OutDir>/<FileName> --frames A-B <scene>
# so that Blender (`blender -b --python-exit-code 1 -P`) and a Python with the bpy module
# (`python`) take the same command: render.py reads its arguments after `--` under both.
specificationVersion: 'jobtemplate-2023-09'
extensions: [TASK_CHUNKING]
name: 'Analytic Bump render {{Param.Frames}}'
description: Render frames of an Analytic Bump scene (scripts/render.py), a chunk of frames per task.
parameterDefinitions:
- name: Blender
  type: STRING
  description: >-
    The command line that runs a Python script with Blender, the script's path to follow it:
    Blender itself (the default), or a Python that has the bpy module ('python', a venv's python).
    Split into words as a shell does (quote a path with spaces).
  default: blender -b --python-exit-code 1 -P
  minLength: 1
- name: ProjectDir
  type: PATH
  objectType: DIRECTORY
  dataFlow: IN
  description: >-
    The Analytic Bump checkout (scripts/render.py in it).  The default '.' is this template's
    folder (farm/openjd): the job then uses the checkout that holds it.
  default: .
- name: OutDir
  type: PATH
  objectType: DIRECTORY
  dataFlow: OUT
  description: Where the frames are written (created).
- name: FileName
  type: STRING
  description: The frames' file name; its '#'s become the zero-padded frame number.
  default: frame_####.png
  minLength: 5
- name: Frames
  type: STRING
  description: The frames to render, e.g. 1-24 (Open Job Description range syntax, also 1-24:2 or 1,5,9).
  default: 1-24
  minLength: 1
- name: ChunkSize
  type: INT
  description: Frames per task (Blender starts once per task; AWS Deadline Cloud takes at most 150).
  default: 1
  minValue: 1
  maxValue: 150
- name: Config
  type: PATH
  objectType: FILE
  dataFlow: IN
  description: render.py's own scene as a JSON object of its flag names (see scripts/render.py); empty for its default scene.
  default: ''
- name: BlendFile
  type: PATH
  objectType: FILE
  dataFlow: IN
  description: A saved .blend to render instead of render.py's own scene (its own scene, camera and settings).
  default: ''
steps:
- name: Render
  parameterSpace:
    taskParameterDefinitions:
    - name: Frame
      type: CHUNK[INT]
      range: '{{Param.Frames}}'
      chunks:
        defaultTaskCount: '{{Param.ChunkSize}}'
        rangeConstraint: NONCONTIGUOUS
  script:
    actions:
      onRun:
        command: bash
        args: ['{{Task.File.Run}}', '{{Param.Blender}}', '{{Param.ProjectDir}}', '{{Param.OutDir}}',
               '{{Param.FileName}}', '{{Task.Param.Frame}}', '{{Param.Config}}', '{{Param.BlendFile}}']
    embeddedFiles:
    - name: Run
      type: TEXT
      filename: render-task.sh
      data: |
        # render-task.sh BLENDER PROJECT_DIR OUT_DIR FILE_NAME FRAMES CONFIG BLEND
        # Values arrive as arguments, never pasted into this script's text.
        set -euo pipefail
        fail() { echo "render.yaml: error: $*" >&2; exit 2; }
        blender_line="$1" project="$2" out_dir="$3" file_name="$4" frames="$5" config="$6" blend="$7"
        eval "blender=($blender_line)" 2>/dev/null || fail "the job parameter Blender is not a command line: $blender_line"
        [ ${#blender[@]} -gt 0 ] || fail "the job parameter Blender is empty"
        command -v "${blender[0]}" >/dev/null 2>&1 \
            || fail "the job parameter Blender names '${blender[0]}', which this worker does not have (set Blender to its Blender, or to a Python with the bpy module)"
        # ProjectDir left at its default is this template's folder: the checkout is two up.
        if [ ! -f "$project/scripts/render.py" ] && [ -f "$project/../../scripts/render.py" ]; then
            project="$project/../.."
        fi
        [ -f "$project/scripts/render.py" ] || fail "no scripts/render.py in ProjectDir $project"
        scene=()
        if [ -n "$blend" ] && [ -n "$config" ]; then
            fail "give the job parameter Config or BlendFile, not both"
        elif [ -n "$blend" ]; then
            scene=(--blend "$blend")
        elif [ -n "$config" ]; then
            scene=(--config "$config")
        fi
        # A chunk is a range expression (1-8, or 1,5,9 and 1-9:2 from a gapped Frames):
        # render.py takes N or A-B, so each plain run is one call and a stepped run one per frame.
        runs=()
        IFS=',' read -r -a items <<< "$frames"
        for item in "${items[@]}"; do
            if [[ "$item" =~ ^-?[0-9]+(--?[0-9]+)?$ ]]; then
                runs+=("$item")
            elif [[ "$item" =~ ^(-?[0-9]+)-(-?[0-9]+):([0-9]+)$ ]]; then
                for ((f = BASH_REMATCH[1]; f <= BASH_REMATCH[2]; f += BASH_REMATCH[3])); do runs+=("$f"); done
            else
                fail "frame chunk '$frames' is not a range of frames"
            fi
        done
        for run in "${runs[@]}"; do
            "${blender[@]}" "$project/scripts/render.py" -- --out "$out_dir/$file_name" --frames "$run" "${scene[@]}"
        done
