// A line-protocol front end to libstage 4.1.1 (no ROS, no GUI), used to record reference
// data for the project's simulator. It loads a Stage world, takes the position model
// called "turtlebot" and its ranger, and answers one request per input line on stdin:
//
//   pose X Y A      place the robot (Stage's SetPose), zero its speed; prints "ok"
//   step V W N      SetSpeed(V, 0, W), then N World::Update() calls of interval_sim each;
//                   prints "X Y A STALLED" (GetGlobalPose, Stalled as 0 or 1)
//   scan            prints the ranger's last ranges, beam 0 at -fov/2 (as stage_ros
//                   publishes them), space-separated, then the sample count as a check
//   quit            exits (as does the end of input)
//
// After loading it prints a line "ready". Every number is printed with 17 significant digits, so the recording is exact. The
// ranger updates during World::Update(), so a scan after "pose" needs a "step 0 0 1".
#include <Stage-4.1/stage.hh>

#include <cstdio>
#include <cstdlib>
#include <unistd.h>
#include <iostream>
#include <sstream>
#include <string>

static Stg::ModelRanger* find_ranger(Stg::Model* robot) {
  std::vector<Stg::Model*>& children = robot->GetChildren();
  for (size_t i = 0; i < children.size(); i++) {
    Stg::ModelRanger* ranger = dynamic_cast<Stg::ModelRanger*>(children[i]);
    if (ranger) return ranger;
  }
  return NULL;
}

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: stage-reference WORLD_FILE < requests" << std::endl;
    return 2;
  }
  Stg::Init(&argc, &argv);
  Stg::World world;
  world.Load(argv[1]);
  Stg::ModelPosition* robot = dynamic_cast<Stg::ModelPosition*>(world.GetModel("turtlebot"));
  if (!robot) {
    std::cerr << "error: no position model called turtlebot in " << argv[1] << std::endl;
    return 1;
  }
  Stg::ModelRanger* ranger = find_ranger(robot);
  if (!ranger) {
    std::cerr << "error: the turtlebot has no ranger" << std::endl;
    return 1;
  }
  // Models update only while subscribed (stage_ros subscribes to both).
  robot->Subscribe();
  ranger->Subscribe();
  // Stage prints its loading banner on stdout without a newline: end it, then say "ready".
  std::cout << std::endl << "ready" << std::endl;

  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    std::string verb;
    in >> verb;
    if (verb == "pose") {
      double x, y, a;
      if (!(in >> x >> y >> a)) { std::cout << "error: pose X Y A" << std::endl; continue; }
      robot->SetSpeed(0, 0, 0);
      robot->SetPose(Stg::Pose(x, y, 0, a));
      std::cout << "ok" << std::endl;
    } else if (verb == "step") {
      double v, w;
      int n;
      if (!(in >> v >> w >> n) || n < 0) { std::cout << "error: step V W N" << std::endl; continue; }
      robot->SetSpeed(v, 0, w);
      for (int i = 0; i < n; i++) world.Update();
      Stg::Pose p = robot->GetGlobalPose();
      std::printf("%.17g %.17g %.17g %d\n", p.x, p.y, p.a, robot->Stalled() ? 1 : 0);
      std::fflush(stdout);
    } else if (verb == "scan") {
      const std::vector<Stg::meters_t>& ranges = ranger->GetSensors()[0].ranges;
      for (size_t i = 0; i < ranges.size(); i++) std::printf("%.17g ", ranges[i]);
      std::printf("%zu\n", ranges.size());
      std::fflush(stdout);
    } else if (verb == "quit") {
      break;
    } else {
      std::cout << "error: unknown request " << verb << std::endl;
    }
  }
  // Stage 4.1.1 crashes in its static teardown (SIGSEGV after main returns): leave at once.
  std::fflush(stdout);
  _exit(0);
}
