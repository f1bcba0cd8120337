// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco job type "Analytic Bump Render": the job of farm/openjd/render.yaml for Flamenco,
// Blender's own render-farm manager.  Put this file in the Manager's scripts/ folder; the
// Manager compiles each submitted job into tasks of chunks of frames, and each task runs the
// same command as the Open Job Description template:
//   blender -b --python-exit-code 1 -P <project>/scripts/render.py -- --out <dir>/<name> --frames A-B <scene>
// Written, not tested: Flamenco's Manager and Worker are not available where this project is
// tested (docs/farm.md says what was run and what was not).  Only its compileJob, run by node
// with a stand-in for the Manager's globals, is checked (tests/blender/test_farm.py, where
// node is installed).

const JOB_TYPE = {
    label: "Analytic Bump Render",
    description: "Render frames of an Analytic Bump scene with scripts/render.py (a saved .blend, or render.py's own scene)",
    settings: [
        // {blender} is the Manager's two-way variable for each Worker's Blender executable.
        { key: "blender", type: "string", default: "{blender}", visible: "submission",
          description: "Blender's executable on the Workers (Blender 4.2 or newer)" },
        { key: "blender_args", type: "string", default: "-b --python-exit-code 1 -P", visible: "submission",
          description: "Blender's arguments before the script (the script's own follow '--')" },
        { key: "project_dir", type: "string", subtype: "dir_path", required: true,
          description: "The Analytic Bump checkout (scripts/render.py in it), as the Workers see it" },
        { key: "blendfile", type: "string", subtype: "file_path", default: "",
          description: "A saved .blend to render with its own settings (no add-on needed on the Workers)" },
        { key: "config", type: "string", subtype: "file_path", default: "",
          description: "Or render.py's own scene as a --config JSON (the add-on's checkout renders it)" },
        { key: "frames", type: "string", required: true, eval: "f'{C.scene.frame_start}-{C.scene.frame_end}'",
          description: "Frames to render, e.g. 1-24 or 1-10,20-30" },
        { key: "chunk_size", type: "int32", default: 1, description: "Frames per task (Blender starts once per task)" },
        { key: "out_dir", type: "string", subtype: "dir_path", required: true, description: "Where the frames go" },
        { key: "file_name", type: "string", default: "frame_####.png",
          description: "The frames' file name; its '#'s become the zero-padded frame number" },
    ],
};

function compileJob(job) {
    const settings = job.settings;
    if (settings.blendfile && settings.config) {
        throw "Give blendfile or config, not both";
    }
    const scene = settings.blendfile ? ["--blend", settings.blendfile]
        : settings.config ? ["--config", settings.config] : [];
    const blenderArgs = settings.blender_args.split(" ").filter((a) => a.length > 0);
    const script = path.join(settings.project_dir, "scripts", "render.py");
    const out = path.join(settings.out_dir, settings.file_name);
    for (const chunk of frameChunker(settings.frames, settings.chunk_size)) {
        const task = author.Task(`render-${chunk}`, "blender");
        // A chunk is "A-B" or, from a gapped frame list, "A-B,C,D-E": render.py takes N or A-B,
        // so each piece is one command of the task (one Blender start each).
        for (const piece of chunk.split(",")) {
            task.addCommand(author.Command("exec", {
                exe: settings.blender,
                args: blenderArgs.concat([script, "--", "--out", out, "--frames", piece], scene),
            }));
        }
        job.addTask(task);
    }
}
