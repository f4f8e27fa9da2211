// BehaviorTree.CPP side of `tines bench engine`: the three shapes of
// core/engine/src/bench.rs built from XML and ticked in a loop, and the peak memory of a
// large tree. Written for this project; links against BehaviorTree.CPP 4.10 (build.sh).
//
//   btcpp-bench tick SHAPE SECONDS   -> prints "ns_per_node_tick N"
//   btcpp-bench rss NODES            -> builds a Sequence of NODES AlwaysSuccess leaves,
//                                       ticks it once, prints "peak_rss_kib N"
#include <behaviortree_cpp/bt_factory.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace
{
constexpr int kLeaves = 1000;
constexpr int kPairs = 100;

class StayRunning : public BT::ActionNodeBase
{
public:
  StayRunning(const std::string& name, const BT::NodeConfig& config)
    : BT::ActionNodeBase(name, config)
  {}
  static BT::PortsList providedPorts()
  {
    return {};
  }
  BT::NodeStatus tick() override
  {
    return BT::NodeStatus::RUNNING;
  }
  void halt() override
  {}
};

std::string shapeXml(char shape, int leaves)
{
  std::string body;
  if(shape == 'a')
  {
    body = "<Sequence>";
    for(int i = 0; i < leaves; i++)
      body += "<AlwaysSuccess/>";
    body += "</Sequence>";
  }
  else if(shape == 'b')
  {
    body = "<Parallel success_count=\"-1\" failure_count=\"1\">";
    for(int i = 0; i < leaves; i++)
      body += "<StayRunning/>";
    body += "</Parallel>";
  }
  else
  {
    body = "<Sequence>";
    for(int i = 0; i < kPairs; i++)
      body += "<Fallback><Inverter><AlwaysFailure/></Inverter><AlwaysSuccess/></Fallback>";
    body += "</Sequence>";
  }
  return "<root BTCPP_format=\"4\"><BehaviorTree ID=\"t\">" + body +
         "</BehaviorTree></root>";
}

long nodeTicks(char shape)
{
  return shape == 'c' ? 3 * kPairs + 1 : kLeaves + 1;
}

long peakRssKib()
{
  std::ifstream f("/proc/self/status");
  std::string line;
  while(std::getline(f, line))
    if(line.rfind("VmHWM:", 0) == 0)
      return std::atol(line.c_str() + 6);
  return -1;
}
}  // namespace

int main(int argc, char** argv)
{
  if(argc < 3)
  {
    std::fprintf(stderr, "usage: btcpp-bench tick SHAPE SECONDS | rss NODES\n");
    return 2;
  }
  BT::BehaviorTreeFactory factory;
  factory.registerNodeType<StayRunning>("StayRunning");
  std::string mode = argv[1];
  if(mode == "rss")
  {
    auto tree = factory.createTreeFromText(shapeXml('a', std::atoi(argv[2])));
    tree.tickOnce();
    std::printf("peak_rss_kib %ld\n", peakRssKib());
    return 0;
  }
  char shape = argv[2][0];
  double seconds = argc > 3 ? std::atof(argv[3]) : 1.0;
  auto tree = factory.createTreeFromText(shapeXml(shape, kLeaves));
  for(int i = 0; i < 100; i++)
    tree.tickExactlyOnce();
  using clock = std::chrono::steady_clock;
  long ticks = 0;
  auto start = clock::now();
  auto limit = start + std::chrono::duration<double>(seconds);
  clock::time_point now;
  do
  {
    for(int i = 0; i < 100; i++)
      tree.tickExactlyOnce();
    ticks += 100;
    now = clock::now();
  } while(now < limit);
  double ns = std::chrono::duration<double, std::nano>(now - start).count();
  std::printf("ns_per_node_tick %.3f\n", ns / double(ticks) / double(nodeTicks(shape)));
  return 0;
}
